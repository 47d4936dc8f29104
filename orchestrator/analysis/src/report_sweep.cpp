// report.md of `mrtb analyze` for a channel sweep (three or more channels; docs/analysis.md, section 8).
#include "report_sections.hpp"

#include <sstream>

namespace mrtb::analysis::output {

// The sweep's own sections. The two-channel report (report.cpp) has sections of the same names, so
// these are in `sweep`.
namespace {
namespace sweep {

std::string sev(const Dataset& d, int c) { return num(d.severity[static_cast<std::size_t>(c)], "%g"); }
const std::string& lab(const Dataset& d, int c) { return d.channel_labels[static_cast<std::size_t>(c)]; }

void settings(std::ostream& o, const Dataset& d, const Options& opt) {
  o << "## Settings and input\n\n| item | value |\n|---|---|\n";
  set_rows(o, d);
  o << " |\n| channels (severity), reference first | ";
  for (int c = 0; c < d.nch(); ++c) o << (c ? ", " : "") << "`" << lab(d, c) << "` (" << sev(d, c) << ")";
  o << " |\n";
  input_rows(o, d, opt);
  o << "| crossover threshold on R | " << num(opt.crossover_threshold_pct, "%g") << " % |\n\n";
  o << "Resampling: one set of " << opt.resamples
    << " paired bootstrap resamples of scenario ids per scenario set, shared by every statistic and every channel "
       "(each channel's B keeps its pairing with its B = 1 baseline and with the other channels). Intervals are "
       "2.5/97.5 percentiles (type 7); in R the references are held at their full-sample values (the second R interval re-selects both in "
       "every resample). The crossover "
       "re-selects every reference inside each resample (it is a selection event) and reports type-1 quantiles "
       "(tested levels). Exact ties in a mean go to the smaller B.\n\n";
}

// Section 1: the reference B per channel and R, the cost of keeping the reference channel's B.
void reference_section(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
  o << "## 1. Reference B per channel and the cost of keeping the reference channel's B, set " << P << "\n\n"
    << "B_ref = lowest-mean B under the channel (stability: share of resamples with the same lowest-mean B). "
       "R = 100 (mean at B_ref("
    << lab(d, 0)
    << ") / mean at B_ref(channel) - 1) under that channel; J_max consequence: "
       "the same two B on J_max. 95% paired-bootstrap intervals.\n\n";
  for (const auto& a : d.allocators) {
    o << "### " << a
      << "\n\n| channel | severity | objective | B_ref | stability | mean at B_ref | R % [95% CI] | R 95% CI, B_ref "
         "re-selected | J_max consequence % [95% CI] |\n"
      << "|---|---:|---|---:|---:|---:|---|---|---|\n";
    for (int ob : {kJSum, kJMax})
      for (int c = 0; c < d.nch(); ++c) {
        const ReferenceRow* x = find_ref_row(r, P, a, ob, c);
        const CommTransferRow* t = c == kIdeal ? nullptr : find_ct_row(r, P, a, ob, c);
        o << "| " << lab(d, c) << " | " << sev(d, c) << " | " << metric_name(ob) << " | " << x->b_ref
          << (x->tied.empty() ? std::string() : " (tie with B = " + tied_list(*x, ' ') + ")") << " | "
          << fx(x->stability, 3) << " | " << fx(x->mean_at_ref, 2) << " | "
          << (t ? pct_ci(t->r) : std::string("(reference)")) << " | "
          << (t ? pct_range(t->r_reselected) : std::string("(reference)")) << " | "
          << (t ? pct_ci(t->jmax_consequence) : std::string("(reference)")) << " |\n";
      }
    o << "\n";
  }
}

// Section 2: the crossover levels.
void crossover_section(std::ostream& o, const Dataset& d, const Results& r, const Options& opt) {
  o << "## 2. Crossover, set " << d.sets.front().name << "\n\n"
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
      << (x.channel < 0 ? std::string("not reached") : lvl(x.level) + " (`" + lab(d, x.channel) + "`)") << " | ["
      << lvl(x.lo) << ", " << lvl(x.hi) << "] | " << fx(x.reached_share, 3) << " | ";
    std::string sh;
    for (int c = 1; c < d.nch(); ++c) {
      const double v = x.level_share[static_cast<std::size_t>(c)];
      if (v <= 0.0) continue;
      sh += (sh.empty() ? "" : "; ") + sev(d, c) + ": " + fx(v, 3);
    }
    o << (sh.empty() ? "-" : sh) << " |\n";
  }
}

// Section 3: Q(B) per channel, a table per (allocator, objective).
void q_section(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
  const int nc = d.nch();
  o << "\n## 3. Q(B) per channel, set " << P << "\n\n"
    << "Q(B) = 100 (mean(B)/mean(1) - 1) in percent under each channel (baseline: B = 1 of the same channel), "
       "95% intervals; means in `q_values.csv`.\n\n";
  for (const auto& a : d.allocators)
    for (int ob : {kJSum, kJMax}) {
      o << "### " << a << ", " << metric_name(ob) << "\n\n| B |";
      for (int c = 0; c < nc; ++c) o << ' ' << lab(d, c) << " |";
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
}

// Sections 4 and 5: cross-fitting of R, and objective transfer under the reference channel.
void crossfit_and_transfer(std::ostream& o, const Dataset& d, const Results& r, const Options& opt) {
  const std::string& P = d.sets.front().name;
  o << "## 4. Cross-fitting of R, set " << P << "\n\n";
  if (r.crossfit.empty())
    o << "Not run (see warnings).\n\n";
  else {
    const int reps = r.crossfit.front().reps;  // 1 when leave-one-out (see warnings)
    o << reps << (reps == 1 ? " repetition of " : " repetitions of ") << opt.folds
      << "-fold cross-fitting over scenario ids: the training folds select B_ref(" << lab(d, 0)
      << ") and B_ref(channel), the held-out fold evaluates R. Selection frequencies are in "
         "`crossfit_selections.csv`.\n\n"
      << "| allocator | analysis | objective | channel | full sample % | mean out-of-fold penalty % | 2.5% | 97.5% |\n"
      << "|---|---|---|---|---:|---:|---:|---:|\n";
    for (const auto& x : r.crossfit)
      o << "| " << x.allocator << " | " << x.analysis << " | " << cf_obj(x) << " | " << lab(d, x.channel) << " | "
        << pct(x.full_sample) << " | " << pct(x.mean) << " | " << pct(x.lo) << " | " << pct(x.hi) << " |\n";
    o << "\n";
  }
  o << "## 5. Objective transfer under the reference channel `" << lab(d, 0) << "`, set " << P << "\n\n"
    << "| allocator | references over | B_ref(J_sum) | B_ref(J_max) | T % [95% CI] |\n|---|---|---:|---:|---|\n";
  for (const auto& t : r.objective_transfer)
    if (t.set == P)
      o << "| " << t.allocator << " | " << (t.excl_b1 ? "B != 1" : "all B") << " | " << t.b_jsum << " | " << t.b_jmax
        << " | " << pct_ci(t.t) << " |\n";
}

// Section 6: the references of the sensitivity sets against the primary set's.
void sensitivity_section(std::ostream& o, const Dataset& d, const Results& r) {
  o << "\n## 6. Sensitivity sets\n\n";
  if (d.sets.size() == 1) {
    o << "No sensitivity set present.\n\n";
    return;
  }
  o << "| set | allocator | objective | channel | B_ref | stability | B_ref in " << d.sets.front().name
    << " | moved |\n"
    << "|---|---|---|---|---:|---:|---:|---|\n";
  for (std::size_t si = 1; si < d.sets.size(); ++si)
    for (const auto& a : d.allocators)
      for (int ob : {kJSum, kJMax})
        for (int c = 0; c < d.nch(); ++c) {
          const auto* x = find_ref_row(r, d.sets[si].name, a, ob, c);
          o << "| " << x->set << " | " << a << " | " << metric_name(ob) << " | " << lab(d, c) << " | " << x->b_ref
            << " | " << fx(x->stability, 3) << " | " << x->primary_b_ref << " | " << (x->moved ? "**yes**" : "no")
            << " |\n";
        }
  o << "\n";
}

void figures_and_files(std::ostream& o, const std::vector<std::string>& figures) {
  o << "Workload Gini per channel: `workload_gini.csv`.\n\n## Figures\n\n";
  if (figures.empty()) o << "No figures were drawn (see warnings).\n\n";
  for (const auto& fname : figures) {
    if (fname == "fig_sweep_references")
      o << "Reference B against channel severity per allocator (marker size: bootstrap stability).\n\n"
        << "![references](fig_sweep_references.png)\n\n";
    else if (fname == "fig_sweep_cost")
      o << "R(a, J_sum), R(a, J_max) and the J_max consequence of the J_sum references against channel "
           "severity, 95% intervals.\n\n"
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
}

}  // namespace sweep
}  // namespace

std::string report_sweep(const Dataset& d, const Results& r, const Options& opt,
                         const std::vector<std::string>& figures) {
  std::ostringstream o;
  o << title(opt, "Channel-sweep analysis", "Channel-sweep analysis");
  o << "Generated by `mrtb analyze` from `" << d.source
    << "`. Definitions and procedures: `docs/analysis.md` "
       "(section 8 for the sweep).\n\n";
  sweep::settings(o, d, opt);
  warnings_section(o, r);
  sweep::reference_section(o, d, r);
  sweep::crossover_section(o, d, r, opt);
  sweep::q_section(o, d, r);
  sweep::crossfit_and_transfer(o, d, r, opt);
  sweep::sensitivity_section(o, d, r);
  sweep::figures_and_files(o, figures);
  return o.str();
}

}  // namespace mrtb::analysis::output
