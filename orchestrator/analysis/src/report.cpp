// report.md of `mrtb analyze` for the two-channel study (an ideal and a loss channel), and the parts
// every report.md shares: the title, the settings rows and the warnings.
#include "report_sections.hpp"

#include <algorithm>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace mrtb::analysis::output {

namespace {

// The campaign the results come from (its manifest's `campaign:`), "" when there is no manifest.
std::string campaign_of(const Options& opt) {
  try {
    const YAML::Node m = YAML::LoadFile((opt.results_dir / "manifest.yaml").string());
    if (m.IsMap() && m["campaign"] && m["campaign"].IsScalar()) return m["campaign"].as<std::string>();
  } catch (const std::exception&) {  // no manifest (a bare table): the title says what it analyses
  }
  return "";
}

const QRow* find_q(const Results& r, const std::string& set, const std::string& a, int ob, int c, int b) {
  for (const auto& q : r.q)
    if (q.set == set && q.allocator == a && q.objective == ob && q.channel == c && q.b == b) return &q;
  return nullptr;
}

const GiniRow* find_g(const Results& r, const std::string& set, const std::string& a, int g, int c, int b) {
  for (const auto& x : r.gini)
    if (x.set == set && x.allocator == a && x.measure == g && x.channel == c && x.b == b) return &x;
  return nullptr;
}

std::string tie_note(const ReferenceRow* x) {
  if (x->tied.empty()) return std::string();
  std::string s = " (tie with B =";
  for (int b : x->tied) {
    s += ' ';
    s += std::to_string(b);
  }
  return s + ")";
}

void settings(std::ostream& o, const Dataset& d, const Options& opt) {
  o << "## Settings and input\n\n| item | value |\n|---|---|\n";
  set_rows(o, d);
  o << " |\n| ideal channel | `" << d.ideal_label << "` |\n| loss channel | `" << d.loss_label << "` |\n";
  input_rows(o, d, opt);
  o << "\n";
  o << "Resampling: the PRNG is `std::mt19937_64`, one stream per purpose seeded explicitly from the analysis seed "
       "(`derive_seed`, docs/analysis.md), with an unbiased rejection mapping to integers that does not use the "
       "standard library's distributions. A bootstrap resample draws n scenario ids with replacement. **The same "
    << opt.resamples
    << " resamples (the same resampled scenario ids) are shared by every statistic of a scenario set**, hence "
       "by all statistics of each (allocator, objective, channel): every condition's mean under a resample comes "
       "from one matrix product of the count vectors with the scenario x condition matrix, so each B keeps its "
       "pairing with the B = 1 baseline and with the other channel. Intervals are 2.5/97.5 percentiles (type 7). "
       "In transfer statistics the references are held fixed at their full-sample values; R also has a second "
       "interval with both references re-selected in every resample (the uncertainty of choosing B_ref). Exact ties in a mean "
       "go to the smaller B.\n\n";
}

// Section 1: mean cost and Q(B) per allocator.
void q_section(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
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
          const QRow* q = find_q(r, P, a, ob, c, b);
          o << " | " << fx(q->mean, 2) << " | " << (b == d.bs.front() ? std::string("(baseline)") : pct_ci(q->q));
        }
      o << " |\n";
    }
    o << "\n";
  }
}

// Section 2: the reference B under each channel.
void references_section(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
  o << "## 2. Reference bundle length (lowest mean over the tested B), set " << P << "\n\n"
    << "Stability = share of the bootstrap resamples whose lowest mean is at the same B.\n\n"
    << "| allocator | objective | ideal B_ref | mean | stability | loss B_ref | mean | stability | moved under loss |\n"
    << "|---|---|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& a : d.allocators)
    for (int ob : {kJSum, kJMax}) {
      const auto* ri = find_ref_row(r, P, a, ob, kIdeal);
      const auto* rl = find_ref_row(r, P, a, ob, kLoss);
      o << "| " << a << " | " << metric_name(ob) << " | " << ri->b_ref << tie_note(ri) << " | "
        << fx(ri->mean_at_ref, 2) << " | " << fx(ri->stability, 3) << " | " << rl->b_ref << tie_note(rl) << " | "
        << fx(rl->mean_at_ref, 2) << " | " << fx(rl->stability, 3) << " | " << (ri->b_ref != rl->b_ref ? "yes" : "no")
        << " |\n";
    }
}

// Sections 3 and 4: objective transfer (ideal channel) and communication transfer.
void transfer_sections(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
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
    << "| allocator | objective | B_ideal | B_loss | loss mean at B_ideal | loss mean at B_loss | R % [95% CI] | R 95% "
       "CI, B_ref re-selected | J_max consequence % [95% CI] |\n"
    << "|---|---|---:|---:|---:|---:|---|---|---|\n";
  for (const auto& t : r.comm_transfer)
    if (t.set == P)
      o << "| " << t.allocator << " | " << metric_name(t.objective) << " | " << t.b_ideal << " | " << t.b_loss << " | "
        << fx(t.loss_at_b_ideal, 2) << " | " << fx(t.loss_at_b_loss, 2) << " | " << pct_ci(t.r) << " | "
        << pct_range(t.r_reselected) << " | " << pct_ci(t.jmax_consequence) << " |\n";
}

// Section 5: cross-fitting penalties and selection frequencies.
void crossfit_section(std::ostream& o, const Dataset& d, const Results& r, const Options& opt) {
  o << "\n## 5. Cross-fitting, set " << d.sets.front().name << "\n\n";
  if (r.crossfit.empty()) {
    o << "Not run (see warnings).\n\n";
    return;
  }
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

// Section 6: workload Gini per allocator.
void gini_section(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
  o << "## 6. Workload Gini, set " << P << "\n\n"
    << "Mean per-run Gini of targets completed and of steps per robot, 95% bootstrap intervals.\n\n";
  for (const auto& a : d.allocators) {
    o << "### " << a << "\n\n| B | Gini targets ideal | Gini targets loss | Gini steps ideal | Gini steps loss |\n"
      << "|---:|---|---|---|---|\n";
    for (int b : d.bs) {
      o << "| " << b;
      for (int g : {kGiniTargets, kGiniSteps})
        for (int c : {kIdeal, kLoss}) o << " | " << val_ci(find_g(r, P, a, g, c, b)->mean, 4);
      o << " |\n";
    }
    o << "\n";
  }
}

// Section 7: the references of the sensitivity sets against the primary set's.
void sensitivity_section(std::ostream& o, const Dataset& d, const Results& r) {
  const std::string& P = d.sets.front().name;
  o << "## 7. Sensitivity sets: reference per (allocator, objective, channel)\n\n";
  if (d.sets.size() == 1) {
    o << "No sensitivity set: this campaign has the one scenario set " << P << ".\n\n";
    return;
  }
  o << "| set | n | allocator | objective | channel | B_ref | mean | stability | B_ref in " << P << " | moved |\n"
    << "|---|---:|---|---|---|---:|---:|---:|---:|---|\n";
  for (std::size_t si = 1; si < d.sets.size(); ++si)
    for (const auto& a : d.allocators)
      for (int ob : {kJSum, kJMax})
        for (int c : {kIdeal, kLoss}) {
          const auto* x = find_ref_row(r, d.sets[si].name, a, ob, c);
          o << "| " << x->set << " | " << d.sets[si].n() << " | " << a << " | " << metric_name(ob) << " | "
            << chan_name(c) << " | " << x->b_ref << tie_note(x) << " | " << fx(x->mean_at_ref, 2) << " | "
            << fx(x->stability, 3) << " | " << x->primary_b_ref << " | " << (x->moved ? "**yes**" : "no") << " |\n";
        }
  o << "\nQ(B), Gini, objective and communication transfer of the sensitivity sets are in the CSV files (column "
       "`set`).\n\n";
}

void figures_and_files(std::ostream& o, const std::vector<std::string>& figures) {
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
}

}  // namespace

std::string title(const Options& opt, const std::string& what, const std::string& fallback) {
  const std::string c = campaign_of(opt);
  return c.empty() ? "# " + fallback + "\n\n" : "# " + what + " of campaign `" + c + "`\n\n";
}

void set_rows(std::ostream& o, const Dataset& d) {
  o << "| primary scenario set | " << d.sets.front().name << " (" << d.sets.front().n() << " scenarios) |\n";
  o << "| sensitivity sets analysed | ";
  if (d.sets.size() == 1) o << "none";
  for (std::size_t i = 1; i < d.sets.size(); ++i)
    o << (i > 1 ? ", " : "") << d.sets[i].name << " (" << d.sets[i].n() << " scenarios)";
  o << " |\n| allocators | ";
  for (std::size_t a = 0; a < d.allocators.size(); ++a) o << (a ? ", " : "") << d.allocators[a];
  o << " |\n| tested B | ";
  for (std::size_t i = 0; i < d.bs.size(); ++i) o << (i ? ", " : "") << d.bs[i];
}

void input_rows(std::ostream& o, const Dataset& d, const Options& opt) {
  o << "| data rows read / used | " << d.stats.rows_total << " / " << d.stats.rows_used << " |\n";
  std::size_t excl = 0, ign = 0;
  for (auto& [_, c] : d.stats.excluded_status) excl += c;
  for (auto& [_, c] : d.stats.ignored_channel) ign += c;
  o << "| rows excluded by status (not `ok`) | " << excl << " |\n| rows with other channel labels (ignored) | " << ign
    << " |\n";
  o << "| analysis seed | " << opt.seed << " |\n| bootstrap resamples | " << opt.resamples << " |\n";
  o << "| cross-fitting | " << opt.reps << " repetitions x " << opt.folds << " folds |\n";
}

void warnings_section(std::ostream& o, const Results& r) {
  o << "## Warnings\n\n";
  if (r.warnings.empty()) o << "None.\n\n";
  for (const auto& w : r.warnings) o << "- " << w << "\n";
  if (!r.warnings.empty()) o << "\n";
}

std::string report(const Dataset& d, const Results& r, const Options& opt, const std::vector<std::string>& figures) {
  std::ostringstream o;
  o << title(opt, "Bundle-length analysis", "Horizon-study analysis");
  o << "Generated by `mrtb analyze` from `" << d.source << "`. Definitions and procedures: `docs/analysis.md`.\n\n";
  settings(o, d, opt);
  warnings_section(o, r);
  q_section(o, d, r);
  references_section(o, d, r);
  transfer_sections(o, d, r);
  crossfit_section(o, d, r, opt);
  gini_section(o, d, r);
  sensitivity_section(o, d, r);
  figures_and_files(o, figures);
  return o.str();
}

}  // namespace mrtb::analysis::output
