// Output of `mrtb analyze`: tidy CSVs, report.md, gnuplot figures; written atomically.
#include "mrtb/analysis/analysis.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "mrtb/core/csv.hpp"

namespace mrtb::analysis {

namespace fs = std::filesystem;

namespace {

std::string num(double x, const char* f = "%.10g") {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}
std::string fx(double x, int prec) {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, x);
  return buf;
}
std::string pct(double x, int prec = 2) {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*f", prec, x);
  return buf;
}
std::string pct_ci(const Interval& i, int prec = 2) {
  return pct(i.est, prec) + " [" + pct(i.lo, prec) + ", " + pct(i.hi, prec) + "]";
}
std::string val_ci(const Interval& i, int prec) {
  return fx(i.est, prec) + " [" + fx(i.lo, prec) + ", " + fx(i.hi, prec) + "]";
}
const char* chan_name(int c) { return c == kIdeal ? "ideal" : "loss"; }
// The `channel` column: ideal/loss in the two-channel study, the channel label in a sweep.
std::string chan_col(const Dataset& d, int c) {
  return d.sweep() ? d.channel_labels[static_cast<std::size_t>(c)] : std::string(chan_name(c));
}

void write_file(const fs::path& p, const std::string& content) {
  std::ofstream f(p, std::ios::binary);
  f << content;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

// --- CSV tables ------------------------------------------------------------------------------
std::string csv_q(const Dataset& d, const Results& r, const Options& opt) {
  std::ostringstream o;
  o << "set,allocator,objective,channel,channel_label,B,n,mean,Q_pct,Q_lo,Q_hi,resamples\n";
  for (const auto& q : r.q)
    o << q.set << ',' << q.allocator << ',' << metric_name(q.objective) << ',' << chan_col(d, q.channel) << ','
      << d.channel_labels[static_cast<std::size_t>(q.channel)] << ',' << q.b << ',' << q.n << ',' << num(q.mean) << ','
      << num(q.q.est) << ',' << num(q.q.lo) << ',' << num(q.q.hi) << ',' << opt.resamples << '\n';
  return o.str();
}
std::string csv_refs(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,objective,channel,B_ref,mean_at_ref,tied_B,bootstrap_stability,primary_set_B_ref,moved\n";
  for (const auto& x : r.references) {
    std::string tied;
    for (std::size_t i = 0; i < x.tied.size(); ++i) {
      if (i) tied += ';';
      tied += std::to_string(x.tied[i]);
    }
    o << x.set << ',' << x.allocator << ',' << metric_name(x.objective) << ',' << chan_col(d, x.channel) << ','
      << x.b_ref << ',' << num(x.mean_at_ref) << ',' << tied << ',' << num(x.stability) << ',' << x.primary_b_ref << ','
      << (x.primary ? "NA" : (x.moved ? "yes" : "no")) << '\n';
  }
  return o.str();
}
std::string csv_ot(const Results& r) {
  std::ostringstream o;
  o << "set,allocator,variant,B_ref_J_sum,B_ref_J_max,mean_J_max_at_J_sum_ref,mean_J_max_at_J_max_ref,T_pct,T_lo,T_"
       "hi\n";
  for (const auto& x : r.objective_transfer)
    o << x.set << ',' << x.allocator << ',' << (x.excl_b1 ? "excl_B1" : "all_B") << ',' << x.b_jsum << ',' << x.b_jmax
      << ',' << num(x.jmax_at_jsum_ref) << ',' << num(x.jmax_at_jmax_ref) << ',' << num(x.t.est) << ',' << num(x.t.lo)
      << ',' << num(x.t.hi) << '\n';
  return o.str();
}
std::string csv_ct(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,objective," << (d.sweep() ? "channel," : "")
    << "B_ideal,B_loss,mean_loss_at_B_ideal,mean_loss_at_B_loss,R_pct,R_lo,R_hi,"
       "mean_loss_J_max_at_B_ideal,mean_loss_J_max_at_B_loss,J_max_consequence_pct,J_max_consequence_lo,"
       "J_max_consequence_hi\n";
  for (const auto& x : r.comm_transfer)
    o << x.set << ',' << x.allocator << ',' << metric_name(x.objective) << ','
      << (d.sweep() ? chan_col(d, x.channel) + "," : std::string()) << x.b_ideal << ',' << x.b_loss << ','
      << num(x.loss_at_b_ideal) << ',' << num(x.loss_at_b_loss) << ',' << num(x.r.est) << ',' << num(x.r.lo) << ','
      << num(x.r.hi) << ',' << num(x.jmax_at_b_ideal) << ',' << num(x.jmax_at_b_loss) << ','
      << num(x.jmax_consequence.est) << ',' << num(x.jmax_consequence.lo) << ',' << num(x.jmax_consequence.hi) << '\n';
  return o.str();
}
std::string cf_obj(const CrossfitRow& x) { return x.objective < 0 ? "J_max" : metric_name(x.objective); }
// Sweep: the objective column followed by the channel column.
std::string cf_obj_ch(const Dataset& d, const CrossfitRow& x) {
  return d.sweep() ? cf_obj(x) + "," + chan_col(d, x.channel) : cf_obj(x);
}
const char* cf_head(const Dataset& d) { return d.sweep() ? "objective,channel" : "objective"; }
std::string csv_cf_summary(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,analysis," << cf_head(d)
    << ",reps,folds,full_sample_pct,mean_penalty_pct,penalty_p2_5,penalty_p97_5\n";
  for (const auto& x : r.crossfit)
    o << x.set << ',' << x.allocator << ',' << x.analysis << ',' << cf_obj_ch(d, x) << ',' << x.reps << ',' << x.folds
      << ',' << num(x.full_sample) << ',' << num(x.mean) << ',' << num(x.lo) << ',' << num(x.hi) << '\n';
  return o.str();
}
std::string csv_cf_sel(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,analysis," << cf_head(d)
    << ",first_role,second_role,B_first,B_second,count,selections,fraction\n";
  for (const auto& x : r.crossfit) {
    const int total = x.reps * x.folds;
    const bool comm = x.analysis == "communication";
    for (const auto& [pr, cnt] : x.selections)
      o << x.set << ',' << x.allocator << ',' << x.analysis << ',' << cf_obj_ch(d, x) << ','
        << (comm ? "B_ideal" : "B_ref_J_sum") << ',' << (comm ? "B_loss" : "B_ref_J_max") << ',' << pr.first << ','
        << pr.second << ',' << cnt << ',' << total << ',' << num(static_cast<double>(cnt) / total) << '\n';
  }
  return o.str();
}
std::string csv_cf_pen(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,analysis," << cf_head(d) << ",rep,penalty_pct\n";
  for (const auto& x : r.crossfit)
    for (std::size_t i = 0; i < x.rep_penalty.size(); ++i)
      o << x.set << ',' << x.allocator << ',' << x.analysis << ',' << cf_obj_ch(d, x) << ',' << (i + 1) << ','
        << num(x.rep_penalty[i]) << '\n';
  return o.str();
}
std::string csv_gini(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,measure,channel,B,n,mean,lo,hi\n";
  for (const auto& x : r.gini)
    o << x.set << ',' << x.allocator << ',' << (x.measure == kGiniTargets ? "targets_completed" : "steps") << ','
      << chan_col(d, x.channel) << ',' << x.b << ',' << x.n << ',' << num(x.mean.est) << ',' << num(x.mean.lo) << ','
      << num(x.mean.hi) << '\n';
  return o.str();
}
std::string csv_info(const Dataset& d, const Results& r, const Options& opt) {
  std::ostringstream o;
  o << "key,value\n";
  o << "source," << mrtb::csv_quote(d.source) << '\n';
  o << "seed," << opt.seed << '\n' << "resamples," << opt.resamples << '\n' << "reps," << opt.reps << '\n';
  o << "folds," << opt.folds << '\n' << "prng,std::mt19937_64 (streams seeded by splitmix64/FNV-1a derivation)\n";
  o << "primary_set," << d.sets.front().name << '\n';
  if (d.sweep()) {
    std::string ch;
    for (int c = 0; c < d.nch(); ++c)
      ch += (c ? ";" : "") + d.channel_labels[static_cast<std::size_t>(c)] + "=" +
            num(d.severity[static_cast<std::size_t>(c)]);
    o << "channels," << mrtb::csv_quote(ch) << '\n'
      << "crossover_threshold_pct," << num(opt.crossover_threshold_pct) << '\n';
  } else {
    o << "ideal_channel," << mrtb::csv_quote(d.ideal_label) << '\n'
      << "loss_channel," << mrtb::csv_quote(d.loss_label) << '\n';
  }
  std::string bs, al;
  for (std::size_t i = 0; i < d.bs.size(); ++i) {
    if (i) bs += ';';
    bs += std::to_string(d.bs[i]);
  }
  for (std::size_t i = 0; i < d.allocators.size(); ++i) {
    if (i) al += ';';
    al += d.allocators[i];
  }
  o << "tested_B," << bs << '\n' << "allocators," << al << '\n';
  for (const auto& s : d.sets) o << "scenarios_" << s.name << ',' << s.n() << '\n';
  o << "rows_total," << d.stats.rows_total << '\n' << "rows_used," << d.stats.rows_used << '\n';
  o << "analysis_seconds," << num(r.analysis_seconds, "%.3f") << '\n';
  o << "warnings," << r.warnings.size() << '\n';
  return o.str();
}

// --- figures -------------------------------------------------------------------------------------
const char* kTermSelect =
    "if (strstrt(GPVAL_TERMINALS, \"pngcairo\") > 0) { pngterm = \"pngcairo\" } else { pngterm = \"png\" }\n";

struct Figure {
  std::string name, data, script;
};

std::string gp_header(const std::string& name, const std::string& what) {
  return "# " + name + ".gp -- generated by `mrtb analyze`; re-run in this folder with: gnuplot " + name + ".gp\n# " +
         what + "\n" + kTermSelect;
}

Figure fig_q(const Dataset& d, const Results& r) {
  Figure f;
  f.name = "fig_q_curves";
  const std::string& set = d.sets.front().name;
  const std::size_t na = d.allocators.size();
  std::ostringstream dat;
  dat << "# Q(B) = 100 (mean(B)/mean(1) - 1) in percent, scenario set " << set << "\n"
      << "# one block per (allocator a, objective o, channel c); gnuplot index = (a*2 + o)*2 + c\n"
      << "# columns: B Q_pct Q_lo Q_hi mean\n";
  for (std::size_t a = 0; a < na; ++a)
    for (int o : {kJSum, kJMax})
      for (int c : {kIdeal, kLoss}) {
        dat << "# " << d.allocators[a] << ' ' << metric_name(o) << ' ' << chan_name(c) << '\n';
        for (const auto& q : r.q)
          if (q.set == set && q.allocator == d.allocators[a] && q.objective == o && q.channel == c)
            dat << q.b << ' ' << num(q.q.est) << ' ' << num(q.q.lo) << ' ' << num(q.q.hi) << ' ' << num(q.mean) << '\n';
        dat << "\n\n";
      }
  f.data = dat.str();
  std::string xt;
  for (std::size_t i = 0; i < d.bs.size(); ++i) {
    if (i) xt += ',';
    xt += std::to_string(d.bs[i]);
  }
  const int height = 120 + 420 * static_cast<int>(na);
  std::ostringstream gp;
  gp << gp_header(f.name, "Q(B) against B, rows allocators, columns objectives; solid ideal, dashed loss");
  gp << "set datafile missing \"NA\"\n";
  gp << "do for [fmt = 1:2] {\n"
     << "  if (fmt == 1) {\n"
     << "    eval(\"set terminal \".pngterm.\" noenhanced size 1200," << height << " background rgb 'white'\")\n"
     << "    set output \"" << f.name << ".png\"\n"
     << "  } else {\n"
     << "    set terminal svg noenhanced size 1200," << height << " dynamic background rgb 'white'\n"
     << "    set output \"" << f.name << ".svg\"\n"
     << "  }\n"
     << "  set multiplot layout " << na << ",2 title \"Q(B) = 100 (mean(B)/mean(B=1) - 1), scenario set " << set
     << ", 95% paired-bootstrap intervals; solid blue: ideal (" << d.ideal_label << "), dashed red: loss ("
     << d.loss_label << ")\"\n"
     << "  set logscale x\n  set xrange [" << 0.85 * d.bs.front() << ":" << 1.2 * d.bs.back() << "]\n"
     << "  set xtics (" << xt << ")\n  set grid ytics\n  unset key\n"
     << "  set xlabel \"bundle length B\"\n  set ylabel \"Q(B) [%]\"\n";
  for (std::size_t a = 0; a < na; ++a)
    for (int o : {kJSum, kJMax}) {
      const std::size_t base = (a * 2 + static_cast<std::size_t>(o)) * 2;
      gp << "  set title \"" << d.allocators[a] << ", " << metric_name(o) << "\"\n"
         << "  plot \"" << f.name << ".dat\" index " << base
         << " using 1:2:3:4 with yerrorlines lw 2 dt 1 pt 7 lc rgb '#1f77b4' title \"ideal (" << d.ideal_label
         << ")\", \\\n       \"\" index " << base + 1
         << " using ($1*1.04):2:3:4 with yerrorlines lw 2 dt 2 pt 5 lc rgb '#d62728' title \"loss (" << d.loss_label
         << ")\", \\\n       0 with lines lc rgb 'gray' notitle\n";
    }
  gp << "  unset multiplot\n  set output\n}\n";
  f.script = gp.str();
  return f;
}

Figure fig_refs(const Dataset& d, const Results& r) {
  Figure f;
  f.name = "fig_references";
  const std::string& set = d.sets.front().name;
  std::ostringstream dat;
  dat << "# references (lowest-mean B) under each channel and the communication transfer R(a,o), set " << set
      << "\n# columns: x label B_ref_ideal B_ref_loss R_pct R_lo R_hi J_max_consequence_pct lo hi\n";
  int x = 0;
  for (const auto& t : r.comm_transfer) {
    if (t.set != set) continue;
    dat << x++ << " \"" << t.allocator << " " << metric_name(t.objective) << "\" " << t.b_ideal << ' ' << t.b_loss
        << ' ' << num(t.r.est) << ' ' << num(t.r.lo) << ' ' << num(t.r.hi) << ' ' << num(t.jmax_consequence.est) << ' '
        << num(t.jmax_consequence.lo) << ' ' << num(t.jmax_consequence.hi) << '\n';
  }
  f.data = dat.str();
  std::string yt;
  for (std::size_t i = 0; i < d.bs.size(); ++i) {
    if (i) yt += ',';
    yt += std::to_string(d.bs[i]);
  }
  std::ostringstream gp;
  gp << gp_header(f.name, "left: reference B per channel; right: cost under loss of keeping the ideal reference");
  gp << "set datafile missing \"NA\"\n";
  gp << "do for [fmt = 1:2] {\n"
     << "  if (fmt == 1) {\n"
     << "    eval(\"set terminal \".pngterm.\" noenhanced size 1400,600 background rgb 'white'\")\n"
     << "    set output \"" << f.name << ".png\"\n"
     << "  } else {\n"
     << "    set terminal svg noenhanced size 1400,600 dynamic background rgb 'white'\n"
     << "    set output \"" << f.name << ".svg\"\n"
     << "  }\n"
     << "  set multiplot layout 1,2 title \"Scenario set " << set << ": references and communication transfer\"\n"
     << "  set xrange [-0.6:" << x - 0.4 << "]\n  set xtics rotate by -30 nomirror\n  set grid ytics\n"
     << "  set key bmargin center horizontal\n"
     << "  set title \"lowest-mean reference B under each channel\"\n"
     << "  set logscale y\n  set yrange [" << 0.8 * d.bs.front() << ":" << 1.25 * d.bs.back() << "]\n"
     << "  set ytics (" << yt << ")\n  set ylabel \"reference B\"\n  set xlabel \"\"\n"
     << "  plot \"" << f.name
     << ".dat\" using ($1-0.12):3:xtic(2) with points pt 7 ps 2 lc rgb '#1f77b4' title \"ideal (" << d.ideal_label
     << ")\", \\\n       \"\" using ($1+0.12):4 with points pt 5 ps 2 lc rgb '#d62728' title \"loss (" << d.loss_label
     << ")\"\n"
     << "  unset logscale y\n  set yrange [*:*]\n  set ytics autofreq\n"
     << "  set title \"cost under loss of keeping the ideal reference (95% bootstrap intervals)\"\n"
     << "  set ylabel \"percent vs the loss reference\"\n"
     << "  set style fill solid 0.5 border -1\n  set boxwidth 0.34\n"
     << "  plot \"" << f.name
     << ".dat\" using ($1-0.18):5:xtic(2) with boxes lc rgb '#9467bd' title \"R(a,o): objective o\", \\\n"
     << "       \"\" using ($1-0.18):5:6:7 with yerrorbars lc rgb 'black' pt 0 notitle, \\\n"
     << "       \"\" using ($1+0.18):8 with boxes lc rgb '#ff7f0e' title \"J_max consequence\", \\\n"
     << "       \"\" using ($1+0.18):8:9:10 with yerrorbars lc rgb 'black' pt 0 notitle, \\\n"
     << "       0 with lines lc rgb 'gray' notitle\n"
     << "  unset multiplot\n  set output\n}\n";
  f.script = gp.str();
  return f;
}

// --- channel sweep (three or more channels; docs/analysis.md, section 8) ---------------------------
const char* kAllocColors[] = {"#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
std::string alloc_color(std::size_t a) { return kAllocColors[a % (sizeof kAllocColors / sizeof *kAllocColors)]; }

const ReferenceRow* find_ref_row(const Results& r, const std::string& set, const std::string& a, int ob, int c) {
  for (const auto& x : r.references)
    if (x.set == set && x.allocator == a && x.objective == ob && x.channel == c) return &x;
  return nullptr;
}
const CommTransferRow* find_ct_row(const Results& r, const std::string& set, const std::string& a, int ob, int c) {
  for (const auto& x : r.comm_transfer)
    if (x.set == set && x.allocator == a && x.objective == ob && x.channel == c) return &x;
  return nullptr;
}
std::string tied_list(const ReferenceRow& x, char sep = ';') {
  std::string tied;
  for (std::size_t i = 0; i < x.tied.size(); ++i) {
    if (i) tied += sep;
    tied += std::to_string(x.tied[i]);
  }
  return tied;
}
const Interval kZero{0.0, 0.0, 0.0};

std::string csv_sweep(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,objective,channel,severity,B_ref,tied_B,mean_at_ref,bootstrap_stability,B_ideal,R_pct,R_lo,"
       "R_hi,J_max_consequence_pct,J_max_consequence_lo,J_max_consequence_hi\n";
  for (const auto& s : d.sets)
    for (const auto& a : d.allocators)
      for (int ob : {kJSum, kJMax})
        for (int c = 0; c < d.nch(); ++c) {
          const ReferenceRow* x = find_ref_row(r, s.name, a, ob, c);
          const ReferenceRow* x0 = find_ref_row(r, s.name, a, ob, kIdeal);
          const CommTransferRow* t = c == kIdeal ? nullptr : find_ct_row(r, s.name, a, ob, c);
          const Interval& rr = t ? t->r : kZero;
          const Interval& jc = t ? t->jmax_consequence : kZero;
          o << s.name << ',' << a << ',' << metric_name(ob) << ',' << chan_col(d, c) << ','
            << num(d.severity[static_cast<std::size_t>(c)]) << ',' << x->b_ref << ',' << tied_list(*x) << ','
            << num(x->mean_at_ref) << ',' << num(x->stability) << ',' << x0->b_ref << ',' << num(rr.est) << ','
            << num(rr.lo) << ',' << num(rr.hi) << ',' << num(jc.est) << ',' << num(jc.lo) << ',' << num(jc.hi) << '\n';
        }
  return o.str();
}

std::string first_level_shares(const Dataset& d, const CrossoverRow& x) {
  std::string out;
  for (int c = 1; c < d.nch(); ++c) {
    const double sh = x.level_share[static_cast<std::size_t>(c)];
    if (sh <= 0.0) continue;
    if (!out.empty()) out += ';';
    out += d.channel_labels[static_cast<std::size_t>(c)] + ":" + num(sh, "%.4f");
  }
  return out;
}

std::string csv_crossover(const Dataset& d, const Results& r) {
  std::ostringstream o;
  o << "set,allocator,objective,event,threshold_pct,channel,level,level_lo,level_hi,reached_share,first_level_shares\n";
  for (const auto& x : r.crossover)
    o << x.set << ',' << x.allocator << ',' << metric_name(x.objective) << ',' << x.kind << ',' << num(x.threshold_pct)
      << ',' << (x.channel < 0 ? std::string("NA") : chan_col(d, x.channel)) << ',' << num(x.level) << ',' << num(x.lo)
      << ',' << num(x.hi) << ',' << num(x.reached_share) << ',' << mrtb::csv_quote(first_level_shares(d, x)) << '\n';
  return o.str();
}

std::string sev_range(const Dataset& d, double& lo, double& hi) {
  lo = d.severity.front();
  hi = d.severity.back();
  const double pad = 0.06 * (hi - lo);
  lo -= pad;
  hi += pad;
  return "[" + num(lo) + ":" + num(hi) + "]";
}

std::string sweep_terminal(const std::string& name, int w, int h) {
  std::ostringstream gp;
  gp << "do for [fmt = 1:2] {\n"
     << "  if (fmt == 1) {\n"
     << "    eval(\"set terminal \".pngterm.\" noenhanced size " << w << "," << h << " background rgb 'white'\")\n"
     << "    set output \"" << name << ".png\"\n"
     << "  } else {\n"
     << "    set terminal svg noenhanced size " << w << "," << h << " dynamic background rgb 'white'\n"
     << "    set output \"" << name << ".svg\"\n"
     << "  }\n";
  return gp.str();
}

std::string channel_xtics(const Dataset& d) {
  std::string xt;
  for (int c = 0; c < d.nch(); ++c) {
    if (c) xt += ", ";
    const double v = d.severity[static_cast<std::size_t>(c)];
    xt.append("\"").append(num(v, "%g")).append("\" ").append(num(v));
  }
  return xt;
}

// The data of a severity figure: one block per (objective o, allocator a), gnuplot index o*na + a, a
// row per channel in severity order: the severity, then what `row(ob, a, c)` gives.
template <class Row>
std::string severity_blocks(const Dataset& d, const std::string& title, const std::string& columns, Row row) {
  const std::size_t na = d.allocators.size();
  std::ostringstream dat;
  dat << "# " << title << ", set " << d.sets.front().name
      << "\n# one block per (objective o, allocator a); gnuplot index = o*" << na << " + a\n# columns: severity "
      << columns << "\n";
  for (int ob : {kJSum, kJMax})
    for (std::size_t a = 0; a < na; ++a) {
      dat << "# " << metric_name(ob) << ' ' << d.allocators[a] << '\n';
      for (int c = 0; c < d.nch(); ++c)
        dat << num(d.severity[static_cast<std::size_t>(c)]) << ' ' << row(ob, a, c) << '\n';
      dat << "\n\n";
    }
  return dat.str();
}

// The plot clauses of one severity panel: a curve per allocator from its block of NAME.dat, x shifted by
// the allocator's offset (`off` apart) so markers and intervals do not overlap.
std::string allocator_curves(const Dataset& d, const std::string& name, int ob, double off, const std::string& cols,
                             const std::string& style) {
  const std::size_t na = d.allocators.size();
  std::ostringstream gp;
  for (std::size_t a = 0; a < na; ++a) {
    const double sh = (static_cast<double>(a) - (static_cast<double>(na) - 1) / 2.0) * off;
    gp << (a ? ", \\\n       " : "") << "\"" << name << ".dat\" index " << static_cast<std::size_t>(ob) * na + a
       << " using ($1+(" << num(sh) << ")):" << cols << " with " << style << " lc rgb '" << alloc_color(a)
       << "' title \"" << d.allocators[a] << "\"";
  }
  return gp.str();
}

// Figure: reference B against severity per allocator; marker size = bootstrap stability.
Figure fig_sweep_refs(const Dataset& d, const Results& r) {
  Figure f;
  f.name = "fig_sweep_references";
  const std::string& set = d.sets.front().name;
  double lo, hi;
  const std::string xr = sev_range(d, lo, hi);
  const double off = 0.012 * (hi - lo);
  f.data = severity_blocks(d, "reference B (lowest mean) against channel severity", "B_ref stability channel",
                           [&](int ob, std::size_t a, int c) {
                             const ReferenceRow* x = find_ref_row(r, set, d.allocators[a], ob, c);
                             return std::to_string(x->b_ref) + ' ' + num(x->stability) + " \"" +
                                    d.channel_labels[static_cast<std::size_t>(c)] + '"';
                           });
  std::string yt;
  for (std::size_t i = 0; i < d.bs.size(); ++i) yt += (i ? "," : "") + std::to_string(d.bs[i]);
  std::ostringstream gp;
  gp << gp_header(f.name, "reference B against channel severity; marker area grows with bootstrap stability");
  gp << "set datafile missing \"NA\"\n" << sweep_terminal(f.name, 1400, 620);
  gp << "  set multiplot layout 1,2 title \"Scenario set " << set
     << ": lowest-mean reference B against channel severity (marker size: bootstrap stability, largest = 1)\"\n"
     << "  set logscale y\n  set yrange [" << 0.8 * d.bs.front() << ":" << 1.3 * d.bs.back() << "]\n"
     << "  set ytics (" << yt << ")\n  set xrange " << xr << "\n  set xtics (" << channel_xtics(d) << ")\n"
     << "  set grid xtics ytics\n  set key top left\n  set xlabel \"channel severity\"\n"
     << "  set ylabel \"reference B\"\n";
  for (int ob : {kJSum, kJMax}) {
    gp << "  set title \"" << metric_name(ob) << "\"\n  plot "
       << allocator_curves(d, f.name, ob, off, "2:(0.4+2.2*$3)", "linespoints pt 7 ps variable lw 2") << "\n";
  }
  gp << "  unset multiplot\n  set output\n}\n";
  f.script = gp.str();
  return f;
}

// Figure: R(a, o) and its J_max consequence against severity, with 95 % intervals.
Figure fig_sweep_cost(const Dataset& d, const Results& r) {
  Figure f;
  f.name = "fig_sweep_cost";
  const std::string& set = d.sets.front().name;
  double lo, hi;
  const std::string xr = sev_range(d, lo, hi);
  const double off = 0.012 * (hi - lo);
  f.data = severity_blocks(d, "cost of keeping the reference channel's B: R(a,o) and its J_max consequence",
                           "R_pct R_lo R_hi J_max_consequence_pct lo hi", [&](int ob, std::size_t a, int c) {
                             const CommTransferRow* t =
                                 c == kIdeal ? nullptr : find_ct_row(r, set, d.allocators[a], ob, c);
                             const Interval& rr = t ? t->r : kZero;
                             const Interval& jc = t ? t->jmax_consequence : kZero;
                             return num(rr.est) + ' ' + num(rr.lo) + ' ' + num(rr.hi) + ' ' + num(jc.est) + ' ' +
                                    num(jc.lo) + ' ' + num(jc.hi);
                           });
  std::ostringstream gp;
  gp << gp_header(f.name, "R(a,o) and its J_max consequence against channel severity, 95% intervals");
  gp << "set datafile missing \"NA\"\n" << sweep_terminal(f.name, 1400, 1000);
  gp << "  set multiplot layout 2,2 title \"Scenario set " << set << ": cost of keeping the reference channel's B ("
     << d.channel_labels.front() << "), 95% paired-bootstrap intervals\"\n"
     << "  set xrange " << xr << "\n  set xtics (" << channel_xtics(d) << ")\n  set grid xtics ytics\n"
     << "  set key top left\n  set xlabel \"channel severity\"\n";
  for (int row = 0; row < 2; ++row)
    for (int ob : {kJSum, kJMax}) {
      const int ucol = row == 0 ? 2 : 5;
      gp << "  set title \""
         << (row == 0 ? std::string("R(a, ") + metric_name(ob) + ")"
                      : std::string("J_max consequence of the ") + metric_name(ob) + " references")
         << "\"\n  set ylabel \"percent vs the channel's own reference\"\n  plot ";
      gp << allocator_curves(d, f.name, ob, off,
                             std::to_string(ucol) + ":" + std::to_string(ucol + 1) + ":" + std::to_string(ucol + 2),
                             "yerrorlines pt 7 lw 2");
      if (row == 0) gp << ", \\\n       5 with lines dt 2 lc rgb 'gray40' title \"5% threshold\"";
      gp << ", \\\n       0 with lines lc rgb 'gray' notitle\n";
    }
  gp << "  unset multiplot\n  set output\n}\n";
  f.script = gp.str();
  return f;
}

// Figure: Q(B) curves per channel as small multiples (rows objectives, columns channels).
Figure fig_sweep_q(const Dataset& d, const Results& r) {
  Figure f;
  f.name = "fig_sweep_q_curves";
  const std::string& set = d.sets.front().name;
  const std::size_t na = d.allocators.size();
  const auto nc = static_cast<std::size_t>(d.nch());
  std::ostringstream dat;
  dat << "# Q(B) = 100 (mean(B)/mean(1) - 1) per channel, set " << set
      << "\n# one block per (objective o, channel c, allocator a); gnuplot index = (o*" << nc << " + c)*" << na
      << " + a\n# columns: B Q_pct Q_lo Q_hi mean\n";
  for (int ob : {kJSum, kJMax})
    for (std::size_t c = 0; c < nc; ++c)
      for (std::size_t a = 0; a < na; ++a) {
        dat << "# " << metric_name(ob) << ' ' << d.channel_labels[c] << ' ' << d.allocators[a] << '\n';
        for (const auto& q : r.q)
          if (q.set == set && q.allocator == d.allocators[a] && q.objective == ob && q.channel == static_cast<int>(c))
            dat << q.b << ' ' << num(q.q.est) << ' ' << num(q.q.lo) << ' ' << num(q.q.hi) << ' ' << num(q.mean) << '\n';
        dat << "\n\n";
      }
  f.data = dat.str();
  std::string xt;
  for (std::size_t i = 0; i < d.bs.size(); ++i) xt += (i ? "," : "") + std::to_string(d.bs[i]);
  const int w = 60 + 330 * static_cast<int>(nc);
  std::ostringstream gp;
  gp << gp_header(f.name, "Q(B) small multiples: rows objectives, columns channels; one curve per allocator");
  gp << "set datafile missing \"NA\"\n" << sweep_terminal(f.name, w, 860);
  gp << "  set multiplot layout 2," << nc << " title \"Scenario set " << set
     << ": Q(B) = 100 (mean(B)/mean(B=1) - 1) per channel, 95% paired-bootstrap intervals\"\n"
     << "  set logscale x\n  set xrange [" << 0.85 * d.bs.front() << ":" << 1.2 * d.bs.back() << "]\n"
     << "  set xtics (" << xt << ")\n  set grid ytics\n  set xlabel \"B\"\n";
  // a shared y range per objective row
  for (int ob : {kJSum, kJMax}) {
    double ymin = 0.0, ymax = 0.0;
    for (const auto& q : r.q)
      if (q.set == set && q.objective == ob) {
        if (std::isfinite(q.q.lo)) ymin = std::min(ymin, q.q.lo);
        if (std::isfinite(q.q.hi)) ymax = std::max(ymax, q.q.hi);
      }
    const double pad = 0.05 * (ymax - ymin + 1e-9);
    gp << "  set yrange [" << num(ymin - pad) << ":" << num(ymax + pad) << "]\n";
    for (std::size_t c = 0; c < nc; ++c) {
      // long labels (e.g. Gilbert-Elliott parameter strings) would overlap: show the severity instead
      const std::string& lab = d.channel_labels[c];
      gp << "  set title \"" << metric_name(ob) << ", "
         << (lab.size() <= 24 ? lab : "severity " + num(d.severity[c], "%g")) << "\"\n";
      gp << "  set ylabel \"" << (c == 0 ? "Q(B) [%]" : "") << "\"\n";
      gp << "  " << (ob == kJSum && c == 0 ? "set key bottom left" : "unset key") << "\n  plot ";
      for (std::size_t a = 0; a < na; ++a) {
        const double shift = 1.0 + 0.03 * (static_cast<double>(a) - (static_cast<double>(na) - 1) / 2.0);
        gp << (a ? ", \\\n       " : "") << "\"" << f.name << ".dat\" index "
           << (static_cast<std::size_t>(ob) * nc + c) * na + a << " using ($1*" << num(shift)
           << "):2:3:4 with yerrorlines pt 7 ps 0.6 lw 1.5 lc rgb '" << alloc_color(a) << "' title \""
           << d.allocators[a] << "\"";
      }
      gp << ", \\\n       0 with lines lc rgb 'gray' notitle\n";
    }
  }
  gp << "  unset multiplot\n  set output\n}\n";
  f.script = gp.str();
  return f;
}

// Runs `gnuplot script` with the working directory `dir`; returns "" on success, else a message.
std::string run_gnuplot(const std::string& gnuplot, const fs::path& dir, const std::string& script) {
  const std::string log = (dir / "gnuplot.log").string();
  const std::string dirs = dir.string();
  const pid_t pid = fork();
  if (pid < 0) return std::string("fork failed: ") + std::strerror(errno);
  if (pid == 0) {
    if (chdir(dirs.c_str()) != 0) _exit(126);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      dup2(devnull, 0);
      close(devnull);
    }
    execl(gnuplot.c_str(), gnuplot.c_str(), script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return std::string("waitpid failed: ") + std::strerror(errno);
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return {};
  if (WIFEXITED(status))
    return "gnuplot exited with status " + std::to_string(WEXITSTATUS(status)) + " on " + script + " (see gnuplot.log)";
  return "gnuplot was killed by signal " + std::to_string(WTERMSIG(status)) + " on " + script;
}

// --- report ----------------------------------------------------------------------------------------
// The campaign the results come from (its manifest's `campaign:`), "" when there is no manifest.
std::string campaign_of(const Options& opt) {
  try {
    const YAML::Node m = YAML::LoadFile((opt.results_dir / "manifest.yaml").string());
    if (m.IsMap() && m["campaign"] && m["campaign"].IsScalar()) return m["campaign"].as<std::string>();
  } catch (const std::exception&) {  // no manifest (a bare table): the title says what it analyses
  }
  return "";
}

// "# <what> of campaign `NAME`", or "# <fallback>" for results without a campaign manifest.
std::string title(const Options& opt, const std::string& what, const std::string& fallback) {
  const std::string c = campaign_of(opt);
  return c.empty() ? "# " + fallback + "\n\n" : "# " + what + " of campaign `" + c + "`\n\n";
}

std::string report(const Dataset& d, const Results& r, const Options& opt, const std::vector<std::string>& figures) {
  const std::string& P = d.sets.front().name;
  const std::size_t na = d.allocators.size();
  std::ostringstream o;
  o << title(opt, "Bundle-length analysis", "Horizon-study analysis");
  o << "Generated by `mrtb analyze` from `" << d.source << "`. Definitions and procedures: `docs/analysis.md`.\n\n";
  o << "## Settings and input\n\n| item | value |\n|---|---|\n";
  o << "| primary scenario set | " << P << " (" << d.sets.front().n() << " scenarios) |\n";
  o << "| sensitivity sets analysed | ";
  if (d.sets.size() == 1) o << "none";
  for (std::size_t i = 1; i < d.sets.size(); ++i)
    o << (i > 1 ? ", " : "") << d.sets[i].name << " (" << d.sets[i].n() << " scenarios)";
  o << " |\n| allocators | ";
  for (std::size_t a = 0; a < na; ++a) o << (a ? ", " : "") << d.allocators[a];
  o << " |\n| tested B | ";
  for (std::size_t i = 0; i < d.bs.size(); ++i) o << (i ? ", " : "") << d.bs[i];
  o << " |\n| ideal channel | `" << d.ideal_label << "` |\n| loss channel | `" << d.loss_label << "` |\n";
  o << "| data rows read / used | " << d.stats.rows_total << " / " << d.stats.rows_used << " |\n";
  std::size_t excl = 0, ign = 0;
  for (auto& [_, c] : d.stats.excluded_status) excl += c;
  for (auto& [_, c] : d.stats.ignored_channel) ign += c;
  o << "| rows excluded by status (not `ok`) | " << excl << " |\n| rows with other channel labels (ignored) | " << ign
    << " |\n";
  o << "| analysis seed | " << opt.seed << " |\n| bootstrap resamples | " << opt.resamples << " |\n";
  o << "| cross-fitting | " << opt.reps << " repetitions x " << opt.folds << " folds |\n\n";
  o << "Resampling: the PRNG is `std::mt19937_64`, one stream per purpose seeded explicitly from the analysis seed "
       "(`derive_seed`, docs/analysis.md), with an unbiased rejection mapping to integers that does not use the "
       "standard library's distributions. A bootstrap resample draws n scenario ids with replacement. **The same "
    << opt.resamples
    << " resamples (the same resampled scenario ids) are shared by every statistic of a scenario set**, hence "
       "by all statistics of each (allocator, objective, channel): every condition's mean under a resample comes "
       "from one matrix product of the count vectors with the scenario x condition matrix, so each B keeps its "
       "pairing with the B = 1 baseline and with the other channel. Intervals are 2.5/97.5 percentiles (type 7). "
       "In transfer statistics the references are held fixed at their full-sample values. Exact ties in a mean "
       "go to the smaller B.\n\n";
  o << "## Warnings\n\n";
  if (r.warnings.empty()) o << "None.\n\n";
  for (const auto& w : r.warnings) o << "- " << w << "\n";
  if (!r.warnings.empty()) o << "\n";

  auto find_q = [&](const std::string& set, const std::string& a, int ob, int c, int b) -> const QRow* {
    for (const auto& q : r.q)
      if (q.set == set && q.allocator == a && q.objective == ob && q.channel == c && q.b == b) return &q;
    return nullptr;
  };
  o << "## 1. Mean cost and Q(B) = 100 (mean(B)/mean(1) - 1), set " << P << "\n\n"
    << "Means in steps; Q in percent with 95% paired-bootstrap intervals. Under each channel the baseline is B = 1 "
       "of the same channel.\n\n";
  for (const auto& a : d.allocators) {
    o << "### " << a << "\n\n| B | J_sum ideal | Q | J_sum loss | Q | J_max ideal | Q | J_max loss | Q |\n"
      << "|---:|---:|---|---:|---|---:|---|---:|---|\n";
    for (int b : d.bs) {
      o << "| " << b;
      for (int ob : {kJSum, kJMax})
        for (int c : {kIdeal, kLoss}) {
          const QRow* q = find_q(P, a, ob, c, b);
          o << " | " << fx(q->mean, 2) << " | " << (b == d.bs.front() ? std::string("(baseline)") : pct_ci(q->q));
        }
      o << " |\n";
    }
    o << "\n";
  }
  auto find_ref = [&](const std::string& set, const std::string& a, int ob, int c) -> const ReferenceRow* {
    for (const auto& x : r.references)
      if (x.set == set && x.allocator == a && x.objective == ob && x.channel == c) return &x;
    return nullptr;
  };
  auto tie_note = [](const ReferenceRow* x) {
    if (x->tied.empty()) return std::string();
    std::string s = " (tie with B =";
    for (int b : x->tied) {
      s += ' ';
      s += std::to_string(b);
    }
    return s + ")";
  };
  o << "## 2. Reference bundle length (lowest mean over the tested B), set " << P << "\n\n"
    << "Stability = share of the bootstrap resamples whose lowest mean is at the same B.\n\n"
    << "| allocator | objective | ideal B_ref | mean | stability | loss B_ref | mean | stability | moved under loss |\n"
    << "|---|---|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& a : d.allocators)
    for (int ob : {kJSum, kJMax}) {
      const auto* ri = find_ref(P, a, ob, kIdeal);
      const auto* rl = find_ref(P, a, ob, kLoss);
      o << "| " << a << " | " << metric_name(ob) << " | " << ri->b_ref << tie_note(ri) << " | "
        << fx(ri->mean_at_ref, 2) << " | " << fx(ri->stability, 3) << " | " << rl->b_ref << tie_note(rl) << " | "
        << fx(rl->mean_at_ref, 2) << " | " << fx(rl->stability, 3) << " | " << (ri->b_ref != rl->b_ref ? "yes" : "no")
        << " |\n";
    }
  o << "\n## 3. Objective transfer under the ideal channel, set " << P << "\n\n"
    << "T = 100 (mean J_max at B_ref(J_sum) / mean J_max at B_ref(J_max) - 1), ideal channel; references fixed at "
       "their full-sample values; 95% paired-bootstrap ratio-of-means interval.\n\n"
    << "| allocator | references over | B_ref(J_sum) | B_ref(J_max) | J_max at B_ref(J_sum) | J_max at B_ref(J_max) | "
       "T % [95% CI] |\n"
    << "|---|---|---:|---:|---:|---:|---|\n";
  for (const auto& t : r.objective_transfer)
    if (t.set == P)
      o << "| " << t.allocator << " | " << (t.excl_b1 ? "B != 1" : "all B") << " | " << t.b_jsum << " | " << t.b_jmax
        << " | " << fx(t.jmax_at_jsum_ref, 2) << " | " << fx(t.jmax_at_jmax_ref, 2) << " | " << pct_ci(t.t) << " |\n";
  o << "\n## 4. Communication transfer, set " << P << "\n\n"
    << "R(a,o) = 100 (mean_loss o at B_ideal / mean_loss o at B_loss - 1) with B_ideal = B_ref(a,o,ideal), B_loss = "
       "B_ref(a,o,loss): the cost under loss of keeping the ideal reference. J_max consequence: the same ratio on "
       "J_max under loss with the same two B.\n\n"
    << "| allocator | objective | B_ideal | B_loss | loss mean at B_ideal | loss mean at B_loss | R % [95% CI] | J_max "
       "consequence % [95% CI] |\n"
    << "|---|---|---:|---:|---:|---:|---|---|\n";
  for (const auto& t : r.comm_transfer)
    if (t.set == P)
      o << "| " << t.allocator << " | " << metric_name(t.objective) << " | " << t.b_ideal << " | " << t.b_loss << " | "
        << fx(t.loss_at_b_ideal, 2) << " | " << fx(t.loss_at_b_loss, 2) << " | " << pct_ci(t.r) << " | "
        << pct_ci(t.jmax_consequence) << " |\n";
  o << "\n## 5. Cross-fitting, set " << P << "\n\n";
  if (r.crossfit.empty())
    o << "Not run (see warnings).\n\n";
  else {
    const int reps = r.crossfit.front().reps;  // 1 when leave-one-out (see warnings)
    o << reps << (reps == 1 ? " repetition of " : " repetitions of ") << opt.folds
      << "-fold cross-fitting over scenario ids (all B and both channels of a scenario in the same fold). In each "
         "fold the other folds select the references (same tie rule) and the held-out fold evaluates the "
         "statistic; the out-of-fold penalty of a repetition is the mean of its "
      << opt.folds << " held-out values. Communication: R(a,o); objective: T (ideal channel).\n\n"
      << "| allocator | analysis | objective | full sample % | mean out-of-fold penalty % | 2.5% | 97.5% |\n"
      << "|---|---|---|---:|---:|---:|---:|\n";
    for (const auto& x : r.crossfit)
      o << "| " << x.allocator << " | " << x.analysis << " | " << cf_obj(x) << " | " << pct(x.full_sample) << " | "
        << pct(x.mean) << " | " << pct(x.lo) << " | " << pct(x.hi) << " |\n";
    o << "\nSelection frequencies over the " << reps * opt.folds
      << " fold selections: communication (B_ideal, B_loss); objective (B_ref(J_sum), B_ref(J_max)).\n\n"
      << "| allocator | analysis | objective | selected pairs: count (share) |\n|---|---|---|---|\n";
    for (const auto& x : r.crossfit) {
      std::vector<std::pair<int, std::pair<int, int>>> v;
      for (const auto& [p, c] : x.selections) v.push_back({c, p});
      std::stable_sort(v.begin(), v.end(), [](const auto& l, const auto& rr) { return l.first > rr.first; });
      o << "| " << x.allocator << " | " << x.analysis << " | " << cf_obj(x) << " | ";
      for (std::size_t i = 0; i < v.size(); ++i)
        o << (i ? "; " : "") << "(" << v[i].second.first << ", " << v[i].second.second << "): " << v[i].first << " ("
          << fx(100.0 * v[i].first / (x.reps * x.folds), 1) << "%)";
      o << " |\n";
    }
    o << "\n";
  }
  o << "## 6. Workload Gini, set " << P << "\n\n"
    << "Mean per-run Gini of targets completed and of steps per robot, 95% bootstrap intervals.\n\n";
  auto find_g = [&](const std::string& a, int g, int c, int b) -> const GiniRow* {
    for (const auto& x : r.gini)
      if (x.set == P && x.allocator == a && x.measure == g && x.channel == c && x.b == b) return &x;
    return nullptr;
  };
  for (const auto& a : d.allocators) {
    o << "### " << a << "\n\n| B | Gini targets ideal | Gini targets loss | Gini steps ideal | Gini steps loss |\n"
      << "|---:|---|---|---|---|\n";
    for (int b : d.bs) {
      o << "| " << b;
      for (int g : {kGiniTargets, kGiniSteps})
        for (int c : {kIdeal, kLoss}) o << " | " << val_ci(find_g(a, g, c, b)->mean, 4);
      o << " |\n";
    }
    o << "\n";
  }
  o << "## 7. Sensitivity sets: reference per (allocator, objective, channel)\n\n";
  if (d.sets.size() == 1)
    o << "No sensitivity set: this campaign has the one scenario set " << P << ".\n\n";
  else {
    o << "| set | n | allocator | objective | channel | B_ref | mean | stability | B_ref in " << P << " | moved |\n"
      << "|---|---:|---|---|---|---:|---:|---:|---:|---|\n";
    for (std::size_t si = 1; si < d.sets.size(); ++si)
      for (const auto& a : d.allocators)
        for (int ob : {kJSum, kJMax})
          for (int c : {kIdeal, kLoss}) {
            const auto* x = find_ref(d.sets[si].name, a, ob, c);
            o << "| " << x->set << " | " << d.sets[si].n() << " | " << a << " | " << metric_name(ob) << " | "
              << chan_name(c) << " | " << x->b_ref << tie_note(x) << " | " << fx(x->mean_at_ref, 2) << " | "
              << fx(x->stability, 3) << " | " << x->primary_b_ref << " | " << (x->moved ? "**yes**" : "no") << " |\n";
          }
    o << "\nQ(B), Gini, objective and communication transfer of the sensitivity sets are in the CSV files (column "
         "`set`).\n\n";
  }
  o << "## Figures\n\n";
  if (figures.empty()) o << "No figures were drawn (see warnings).\n\n";
  for (const auto& fname : figures) {
    if (fname == "fig_q_curves")
      o << "Figure 1. Q(B) against B (rows allocators, columns objectives), solid ideal, dashed loss, 95% "
           "intervals.\n\n"
        << "![Q(B)](fig_q_curves.png)\n\n";
    else
      o << "Figure 2. Left: reference B under each channel. Right: cost under loss of keeping the ideal reference "
           "R(a,o) and its J_max consequence, 95% intervals.\n\n![references](fig_references.png)\n\n";
  }
  o << "## Files\n\n"
    << "| file | content |\n|---|---|\n"
    << "| `q_values.csv` | mean and Q(B) with interval per set, allocator, objective, channel, B |\n"
    << "| `references.csv` | lowest-mean reference B per set, allocator, objective, channel; moved vs primary |\n"
    << "| `objective_transfer.csv` | T with interval, all B and excluding B = 1 |\n"
    << "| `communication_transfer.csv` | R(a,o) and the J_max consequence with intervals |\n"
    << "| `crossfit_summary.csv` | out-of-fold penalties (mean, 2.5/97.5 percentiles over repetitions) |\n"
    << "| `crossfit_selections.csv` | selection frequencies of reference pairs |\n"
    << "| `crossfit_penalties.csv` | out-of-fold penalty per repetition |\n"
    << "| `workload_gini.csv` | mean Gini of targets completed and of steps, with intervals |\n"
    << "| `run_info.csv` | settings and input counts |\n"
    << "| `fig_*.{png,svg,gp,dat}` | figures, their gnuplot scripts and data |\n";
  return o.str();
}

// report.md of a channel sweep (three or more channels).
std::string report_sweep(const Dataset& d, const Results& r, const Options& opt,
                         const std::vector<std::string>& figures) {
  const std::string& P = d.sets.front().name;
  const std::size_t na = d.allocators.size();
  const int nc = d.nch();
  auto sev = [&](int c) { return num(d.severity[static_cast<std::size_t>(c)], "%g"); };
  auto lab = [&](int c) { return d.channel_labels[static_cast<std::size_t>(c)]; };
  std::ostringstream o;
  o << title(opt, "Channel-sweep analysis", "Channel-sweep analysis");
  o << "Generated by `mrtb analyze` from `" << d.source
    << "`. Definitions and procedures: `docs/analysis.md` "
       "(section 8 for the sweep).\n\n";
  o << "## Settings and input\n\n| item | value |\n|---|---|\n";
  o << "| primary scenario set | " << P << " (" << d.sets.front().n() << " scenarios) |\n";
  o << "| sensitivity sets analysed | ";
  if (d.sets.size() == 1) o << "none";
  for (std::size_t i = 1; i < d.sets.size(); ++i)
    o << (i > 1 ? ", " : "") << d.sets[i].name << " (" << d.sets[i].n() << " scenarios)";
  o << " |\n| allocators | ";
  for (std::size_t a = 0; a < na; ++a) o << (a ? ", " : "") << d.allocators[a];
  o << " |\n| tested B | ";
  for (std::size_t i = 0; i < d.bs.size(); ++i) o << (i ? ", " : "") << d.bs[i];
  o << " |\n| channels (severity), reference first | ";
  for (int c = 0; c < nc; ++c) o << (c ? ", " : "") << "`" << lab(c) << "` (" << sev(c) << ")";
  o << " |\n| data rows read / used | " << d.stats.rows_total << " / " << d.stats.rows_used << " |\n";
  std::size_t excl = 0, ign = 0;
  for (auto& [_, c] : d.stats.excluded_status) excl += c;
  for (auto& [_, c] : d.stats.ignored_channel) ign += c;
  o << "| rows excluded by status (not `ok`) | " << excl << " |\n| rows with other channel labels (ignored) | " << ign
    << " |\n";
  o << "| analysis seed | " << opt.seed << " |\n| bootstrap resamples | " << opt.resamples << " |\n";
  o << "| cross-fitting | " << opt.reps << " repetitions x " << opt.folds << " folds |\n";
  o << "| crossover threshold on R | " << num(opt.crossover_threshold_pct, "%g") << " % |\n\n";
  o << "Resampling: one set of " << opt.resamples
    << " paired bootstrap resamples of scenario ids per scenario set, shared by every statistic and every channel "
       "(each channel's B keeps its pairing with its B = 1 baseline and with the other channels). Intervals are "
       "2.5/97.5 percentiles (type 7); in R the references are held at their full-sample values. The crossover "
       "re-selects every reference inside each resample (it is a selection event) and reports type-1 quantiles "
       "(tested levels). Exact ties in a mean go to the smaller B.\n\n";
  o << "## Warnings\n\n";
  if (r.warnings.empty()) o << "None.\n\n";
  for (const auto& w : r.warnings) o << "- " << w << "\n";
  if (!r.warnings.empty()) o << "\n";

  o << "## 1. Reference B per channel and the cost of keeping the reference channel's B, set " << P << "\n\n"
    << "B_ref = lowest-mean B under the channel (stability: share of resamples with the same lowest-mean B). "
       "R = 100 (mean at B_ref("
    << lab(0)
    << ") / mean at B_ref(channel) - 1) under that channel; J_max consequence: "
       "the same two B on J_max. 95% paired-bootstrap intervals.\n\n";
  for (const auto& a : d.allocators) {
    o << "### " << a
      << "\n\n| channel | severity | objective | B_ref | stability | mean at B_ref | R % [95% CI] | J_max consequence "
         "% [95% CI] |\n"
      << "|---|---:|---|---:|---:|---:|---|---|\n";
    for (int ob : {kJSum, kJMax})
      for (int c = 0; c < nc; ++c) {
        const ReferenceRow* x = find_ref_row(r, P, a, ob, c);
        const CommTransferRow* t = c == kIdeal ? nullptr : find_ct_row(r, P, a, ob, c);
        o << "| " << lab(c) << " | " << sev(c) << " | " << metric_name(ob) << " | " << x->b_ref
          << (x->tied.empty() ? std::string() : " (tie with B = " + tied_list(*x, ' ') + ")") << " | "
          << fx(x->stability, 3) << " | " << fx(x->mean_at_ref, 2) << " | "
          << (t ? pct_ci(t->r) : std::string("(reference)")) << " | "
          << (t ? pct_ci(t->jmax_consequence) : std::string("(reference)")) << " |\n";
      }
    o << "\n";
  }
  o << "## 2. Crossover, set " << P << "\n\n"
    << "Per allocator and objective, the lowest severity at which (a) the reference B differs from the reference "
       "channel's (`reference_moves`) and (b) keeping the reference channel's B costs more than "
    << num(opt.crossover_threshold_pct, "%g")
    << "% (`R_above_threshold`). Interval: 2.5/97.5% type-1 quantiles of the resampled crossover level, references "
       "re-selected in each resample; `not reached` = no tested level. Shares: fraction of resamples whose first "
       "level is that channel.\n\n"
    << "| allocator | objective | event | level (channel) | 95% interval | resamples reaching | first-level shares |\n"
    << "|---|---|---|---|---|---:|---|\n";
  auto lvl = [&](double v) { return std::isfinite(v) ? num(v, "%g") : std::string("not reached"); };
  for (const auto& x : r.crossover) {
    o << "| " << x.allocator << " | " << metric_name(x.objective) << " | " << x.kind << " | "
      << (x.channel < 0 ? std::string("not reached") : lvl(x.level) + " (`" + lab(x.channel) + "`)") << " | ["
      << lvl(x.lo) << ", " << lvl(x.hi) << "] | " << fx(x.reached_share, 3) << " | ";
    std::string sh;
    for (int c = 1; c < nc; ++c) {
      const double v = x.level_share[static_cast<std::size_t>(c)];
      if (v <= 0.0) continue;
      sh += (sh.empty() ? "" : "; ") + sev(c) + ": " + fx(v, 3);
    }
    o << (sh.empty() ? "-" : sh) << " |\n";
  }
  o << "\n## 3. Q(B) per channel, set " << P << "\n\n"
    << "Q(B) = 100 (mean(B)/mean(1) - 1) in percent under each channel (baseline: B = 1 of the same channel), "
       "95% intervals; means in `q_values.csv`.\n\n";
  for (const auto& a : d.allocators)
    for (int ob : {kJSum, kJMax}) {
      o << "### " << a << ", " << metric_name(ob) << "\n\n| B |";
      for (int c = 0; c < nc; ++c) o << ' ' << lab(c) << " |";
      o << "\n|---:|";
      for (int c = 0; c < nc; ++c) o << "---|";
      o << "\n";
      for (int b : d.bs) {
        o << "| " << b;
        for (int c = 0; c < nc; ++c) {
          const QRow* q = nullptr;
          for (const auto& x : r.q)
            if (x.set == P && x.allocator == a && x.objective == ob && x.channel == c && x.b == b) q = &x;
          o << " | " << (b == d.bs.front() ? "mean " + fx(q->mean, 2) : pct_ci(q->q, 1));
        }
        o << " |\n";
      }
      o << "\n";
    }
  o << "## 4. Cross-fitting of R, set " << P << "\n\n";
  if (r.crossfit.empty())
    o << "Not run (see warnings).\n\n";
  else {
    const int reps = r.crossfit.front().reps;  // 1 when leave-one-out (see warnings)
    o << reps << (reps == 1 ? " repetition of " : " repetitions of ") << opt.folds
      << "-fold cross-fitting over scenario ids: the training folds select B_ref(" << lab(0)
      << ") and B_ref(channel), the held-out fold evaluates R. Selection frequencies are in "
         "`crossfit_selections.csv`.\n\n"
      << "| allocator | analysis | objective | channel | full sample % | mean out-of-fold penalty % | 2.5% | 97.5% |\n"
      << "|---|---|---|---|---:|---:|---:|---:|\n";
    for (const auto& x : r.crossfit)
      o << "| " << x.allocator << " | " << x.analysis << " | " << cf_obj(x) << " | " << lab(x.channel) << " | "
        << pct(x.full_sample) << " | " << pct(x.mean) << " | " << pct(x.lo) << " | " << pct(x.hi) << " |\n";
    o << "\n";
  }
  o << "## 5. Objective transfer under the reference channel `" << lab(0) << "`, set " << P << "\n\n"
    << "| allocator | references over | B_ref(J_sum) | B_ref(J_max) | T % [95% CI] |\n|---|---|---:|---:|---|\n";
  for (const auto& t : r.objective_transfer)
    if (t.set == P)
      o << "| " << t.allocator << " | " << (t.excl_b1 ? "B != 1" : "all B") << " | " << t.b_jsum << " | " << t.b_jmax
        << " | " << pct_ci(t.t) << " |\n";
  o << "\n## 6. Sensitivity sets\n\n";
  if (d.sets.size() == 1)
    o << "No sensitivity set present.\n\n";
  else {
    o << "| set | allocator | objective | channel | B_ref | stability | B_ref in " << P << " | moved |\n"
      << "|---|---|---|---|---:|---:|---:|---|\n";
    for (std::size_t si = 1; si < d.sets.size(); ++si)
      for (const auto& a : d.allocators)
        for (int ob : {kJSum, kJMax})
          for (int c = 0; c < nc; ++c) {
            const auto* x = find_ref_row(r, d.sets[si].name, a, ob, c);
            o << "| " << x->set << " | " << a << " | " << metric_name(ob) << " | " << lab(c) << " | " << x->b_ref
              << " | " << fx(x->stability, 3) << " | " << x->primary_b_ref << " | " << (x->moved ? "**yes**" : "no")
              << " |\n";
          }
    o << "\n";
  }
  o << "Workload Gini per channel: `workload_gini.csv`.\n\n## Figures\n\n";
  if (figures.empty()) o << "No figures were drawn (see warnings).\n\n";
  for (const auto& fname : figures) {
    if (fname == "fig_sweep_references")
      o << "Reference B against channel severity per allocator (marker size: bootstrap stability).\n\n"
        << "![references](fig_sweep_references.png)\n\n";
    else if (fname == "fig_sweep_cost")
      o << "R(a,o) and its J_max consequence against channel severity, 95% intervals.\n\n"
        << "![cost](fig_sweep_cost.png)\n\n";
    else
      o << "Q(B) per channel (small multiples), 95% intervals.\n\n![Q(B)](fig_sweep_q_curves.png)\n\n";
  }
  o << "## Files\n\n| file | content |\n|---|---|\n"
    << "| `channel_sweep.csv` | per set, allocator, objective, channel: severity, B_ref, stability, R and J_max "
       "consequence with intervals |\n"
    << "| `crossover.csv` | crossover levels with bootstrap intervals and first-level shares |\n"
    << "| `q_values.csv`, `references.csv`, `communication_transfer.csv`, `objective_transfer.csv`, "
       "`workload_gini.csv` | as in the two-channel analysis, `channel` = the label |\n"
    << "| `crossfit_summary.csv`, `crossfit_selections.csv`, `crossfit_penalties.csv` | cross-fitting per lossy "
       "channel |\n"
    << "| `run_info.csv` | settings and input counts |\n"
    << "| `fig_sweep_*.{png,svg,gp,dat}` | figures, their gnuplot scripts and data |\n";
  return o.str();
}

}  // namespace

mrtb::OutputTarget analysis_target(const Options& opt) {
  mrtb::OutputTarget t;
  t.option = opt.out_dir.empty() ? "" : "--out";
  t.what = "analysis folder";
  t.path = (opt.out_dir.empty() ? opt.results_dir / "analysis" : opt.out_dir).string();
  t.force = opt.force;
  t.inputs = {opt.results_dir.string()};
  t.earlier = [](const fs::path& f, bool force) {
    std::error_code ec;
    if (!mrtb::read_folder_marker(f) && fs::is_regular_file(fs::symlink_status(f / "report.md", ec)) &&
        fs::is_regular_file(fs::symlink_status(f / "run_info.csv", ec)))
      return mrtb::older_mrtb_folder("an analysis folder", "a report.md and a run_info.csv");
    return mrtb::earlier_marked_folder(f, force, "analysis", "analysis folder", nullptr);
  };
  return t;
}

fs::path write_outputs(const Dataset& d, Results& r, const Options& opt) {
  mrtb::StagedFolder folder(analysis_target(opt), "analysis");
  const fs::path tmp = folder.staging();
  std::vector<std::string> figures;
  if (opt.figures) {
    const std::vector<Figure> figs =
        d.sweep() ? std::vector<Figure>{fig_sweep_refs(d, r), fig_sweep_cost(d, r), fig_sweep_q(d, r)}
                  : std::vector<Figure>{fig_q(d, r), fig_refs(d, r)};
    for (const auto& f : figs) {
      write_file(tmp / (f.name + ".dat"), f.data);
      write_file(tmp / (f.name + ".gp"), f.script);
    }
    if (access(opt.gnuplot.c_str(), X_OK) != 0) {
      r.warnings.push_back("gnuplot not found at " + opt.gnuplot +
                           ": figures not drawn (their .gp scripts and .dat files are written; run `gnuplot " +
                           figs.front().name + ".gp` in the output folder)");
    } else {
      for (const auto& f : figs) {
        const std::string err = run_gnuplot(opt.gnuplot, tmp, f.name + ".gp");
        if (err.empty() && fs::exists(tmp / (f.name + ".png")) && fs::exists(tmp / (f.name + ".svg")))
          figures.push_back(f.name);
        else
          r.warnings.push_back("figure " + f.name + " not drawn: " + (err.empty() ? "no output produced" : err));
      }
      std::error_code ec;
      if (fs::exists(tmp / "gnuplot.log", ec) && fs::file_size(tmp / "gnuplot.log", ec) == 0)
        fs::remove(tmp / "gnuplot.log", ec);
    }
  }
  for (const auto& w : r.warnings)
    if (!opt.quiet) std::cerr << "warning: mrtb analyze: " << w << "\n";
  write_file(tmp / "q_values.csv", csv_q(d, r, opt));
  write_file(tmp / "references.csv", csv_refs(d, r));
  write_file(tmp / "objective_transfer.csv", csv_ot(r));
  write_file(tmp / "communication_transfer.csv", csv_ct(d, r));
  write_file(tmp / "crossfit_summary.csv", csv_cf_summary(d, r));
  write_file(tmp / "crossfit_selections.csv", csv_cf_sel(d, r));
  write_file(tmp / "crossfit_penalties.csv", csv_cf_pen(d, r));
  write_file(tmp / "workload_gini.csv", csv_gini(d, r));
  write_file(tmp / "run_info.csv", csv_info(d, r, opt));
  if (d.sweep()) {
    write_file(tmp / "channel_sweep.csv", csv_sweep(d, r));
    write_file(tmp / "crossover.csv", csv_crossover(d, r));
    write_file(tmp / "report.md", report_sweep(d, r, opt, figures));
  } else {
    write_file(tmp / "report.md", report(d, r, opt, figures));
  }
  folder.commit();
  return folder.path();
}

Results run_analysis(const Options& opt) {
  mrtb::check_writable(analysis_target(opt));  // before the analysis runs
  const Dataset d = load_dataset(opt);
  Results r = analyze(d, opt);
  const fs::path out = write_outputs(d, r, opt);
  if (!opt.quiet)  // plain lines like every other command's (no logger timestamps)
    std::cerr << "mrtb analyze: " << d.stats.rows_used << " rows, " << d.sets.size() << " scenario set(s), analysis "
              << std::fixed << std::setprecision(2) << r.analysis_seconds << " s; wrote " << out.string() << "\n";
  return r;
}

}  // namespace mrtb::analysis
