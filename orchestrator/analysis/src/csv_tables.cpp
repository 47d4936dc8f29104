// The tidy CSV tables of `mrtb analyze` (docs/analysis.md "Output").
#include "output_internal.hpp"

#include <sstream>

#include "mrtb/core/csv.hpp"

namespace mrtb::analysis::output {

namespace {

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
       "J_max_consequence_hi,R_reselected_lo,R_reselected_hi\n";
  for (const auto& x : r.comm_transfer)
    o << x.set << ',' << x.allocator << ',' << metric_name(x.objective) << ','
      << (d.sweep() ? chan_col(d, x.channel) + "," : std::string()) << x.b_ideal << ',' << x.b_loss << ','
      << num(x.loss_at_b_ideal) << ',' << num(x.loss_at_b_loss) << ',' << num(x.r.est) << ',' << num(x.r.lo) << ','
      << num(x.r.hi) << ',' << num(x.jmax_at_b_ideal) << ',' << num(x.jmax_at_b_loss) << ','
      << num(x.jmax_consequence.est) << ',' << num(x.jmax_consequence.lo) << ',' << num(x.jmax_consequence.hi) << ','
      << num(x.r_reselected.lo) << ',' << num(x.r_reselected.hi) << '\n';
  return o.str();
}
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

}  // namespace

void write_tables(const std::filesystem::path& dir, const Dataset& d, const Results& r, const Options& opt) {
  write_file(dir / "q_values.csv", csv_q(d, r, opt));
  write_file(dir / "references.csv", csv_refs(d, r));
  write_file(dir / "objective_transfer.csv", csv_ot(r));
  write_file(dir / "communication_transfer.csv", csv_ct(d, r));
  write_file(dir / "crossfit_summary.csv", csv_cf_summary(d, r));
  write_file(dir / "crossfit_selections.csv", csv_cf_sel(d, r));
  write_file(dir / "crossfit_penalties.csv", csv_cf_pen(d, r));
  write_file(dir / "workload_gini.csv", csv_gini(d, r));
  write_file(dir / "run_info.csv", csv_info(d, r, opt));
  if (d.sweep()) {
    write_file(dir / "channel_sweep.csv", csv_sweep(d, r));
    write_file(dir / "crossover.csv", csv_crossover(d, r));
  }
}

}  // namespace mrtb::analysis::output
