// Clocks side by side (docs/analysis.md section 9): the rows of a real-time clock (channel labels
// `LABEL@realtime_xS`) against the virtual rows of the same scenarios, with paired-bootstrap intervals.
#include "mrtb/analysis/analysis.hpp"
#include "mrtb/analysis/stats.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>

namespace mrtb::analysis {

namespace {

std::string fmt(double x, const char* f) {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}
std::string ci(const Interval& i, const char* f) {
  return fmt(i.est, f) + " [" + fmt(i.lo, f) + ", " + fmt(i.hi, f) + "]";
}
bool excludes_zero(const Interval& i) { return std::isfinite(i.lo) && std::isfinite(i.hi) && (i.lo > 0 || i.hi < 0); }

// The real-time clocks of the table: suffixes S such that every analysed channel L has rows `L@S`.
std::vector<std::string> realtime_clocks(const Dataset& d) {
  std::set<std::string> suffixes;
  for (const auto& [label, _] : d.stats.ignored_channel) {
    const auto at = label.rfind('@');
    if (at != std::string::npos && at + 1 < label.size()) suffixes.insert(label.substr(at + 1));
  }
  std::vector<std::string> out;
  for (const auto& s : suffixes) {
    bool all = true;
    for (const auto& l : d.channel_labels) all = all && d.stats.ignored_channel.count(l + "@" + s) > 0;
    if (all) out.push_back(s);
  }
  return out;
}

// One scenario set of the two-clock dataset: channels 0..K-1 virtual, K..2K-1 real time.
class SetComparison {
 public:
  SetComparison(const Dataset& d, const SetData& s, const Options& opt, ClockComparison& out)
      : d_(d), s_(s), opt_(opt), out_(out), k_(d.nch() / 2), nb_(d.nb()), all_b_(nb_, 1), no_b1_(nb_, 1) {
    no_b1_[0] = 0;
    mu_ = (s.y.colwise().sum().transpose() / static_cast<double>(s.n())).eval();
    const auto R = static_cast<std::size_t>(opt.resamples);
    m_.resize(static_cast<Eigen::Index>(R), s.y.cols());
    Rng rng(derive_seed(opt.seed, "clocks/" + out.clock + "/" + s.name));
    for (std::size_t r0 = 0; r0 < R; r0 += kBootstrapChunk) {
      const std::size_t len = std::min(kBootstrapChunk, R - r0);
      const Eigen::MatrixXd w = bootstrap_counts(rng, s.n(), len);
      m_.middleRows(static_cast<Eigen::Index>(r0), static_cast<Eigen::Index>(len)).noalias() =
          (w * s.y) / static_cast<double>(s.n());
    }
  }

  void run(bool primary) {
    for (std::size_t a = 0; a < d_.allocators.size(); ++a)
      for (int o : {kJSum, kJMax}) {
        for (int c = 0; c < k_; ++c) {
          conditions(a, o, c);
          reference(a, o, c);
        }
        for (int c = 1; c < k_; ++c) {
          moves(a, o, c);
          transfer(a, o, c);
        }
      }
    for (std::size_t a = 0; a < d_.allocators.size(); ++a) objective_transfer(a);
    if (primary) crossfit();  // primary set only, as section 4
  }

 private:
  std::size_t col(std::size_t a, int c, int o, std::size_t b) const { return d_.col(a, c, o, b); }
  double mu(std::size_t c) const { return mu_(static_cast<Eigen::Index>(c)); }
  double m(Eigen::Index r, std::size_t c) const { return m_(r, static_cast<Eigen::Index>(c)); }
  const std::string& label(int c) const { return out_.channels[static_cast<std::size_t>(c)]; }
  std::string who(std::size_t a, int o) const { return d_.allocators[a] + " " + metric_name(o); }

  // Interval of f(resample means) with the estimate f(full-sample means).
  template <class F>
  Interval boot(F&& f) const {
    std::vector<double> v(static_cast<std::size_t>(m_.rows()));
    for (Eigen::Index r = 0; r < m_.rows(); ++r)
      v[static_cast<std::size_t>(r)] = f([&](std::size_t c) { return m(r, c); });
    const auto [lo, hi] = percentiles(v, 0.025, 0.975);
    return Interval{f([&](std::size_t c) { return mu(c); }), lo, hi};
  }

  // The lowest-mean B index of (a, o, channel ch of the two-clock dataset) under the means `at`.
  template <class At>
  int ref(std::size_t a, int o, int ch, At&& at) const {
    Eigen::VectorXd v(static_cast<Eigen::Index>(nb_));
    for (std::size_t b = 0; b < nb_; ++b) v(static_cast<Eigen::Index>(b)) = at(col(a, ch, o, b));
    return argmin_first(v, all_b_);
  }
  int ref_full(std::size_t a, int o, int ch) const {
    return ref(a, o, ch, [&](std::size_t c) { return mu(c); });
  }

  ClockFinding finding(std::size_t a, int o, int c, const char* kind) const {
    ClockFinding f;
    f.set = s_.name;
    f.allocator = d_.allocators[a];
    f.kind = kind;
    f.objective = o;
    f.channel = c;
    return f;
  }

  // Per B: both means, real time - virtual, Q per clock and its difference; one verdict per (a, o, c).
  void conditions(std::size_t a, int o, int c) {
    std::vector<std::string> differ;
    for (std::size_t b = 0; b < nb_; ++b) {
      const std::size_t v = col(a, c, o, b), rt = col(a, c + k_, o, b);
      const std::size_t v1 = col(a, c, o, 0), rt1 = col(a, c + k_, o, 0);
      ClockRow row;
      row.set = s_.name;
      row.allocator = d_.allocators[a];
      row.objective = o;
      row.channel = c;
      row.b = d_.bs[b];
      row.n = s_.n();
      row.mean_virtual = mu(v);
      row.mean_realtime = mu(rt);
      row.diff = boot([&](auto at) { return at(rt) - at(v); });
      row.q_virtual = boot([&](auto at) { return pct_ratio(at(v), at(v1)); });
      row.q_realtime = boot([&](auto at) { return pct_ratio(at(rt), at(rt1)); });
      row.q_diff = boot([&](auto at) { return pct_ratio(at(rt), at(rt1)) - pct_ratio(at(v), at(v1)); });
      if (excludes_zero(row.diff)) differ.push_back(std::to_string(d_.bs[b]) + " (" + fmt(row.diff.est, "%+.2f") + ")");
      out_.rows.push_back(row);
    }
    ClockFinding f = finding(a, o, c, "mean_difference");
    f.virtual_value = static_cast<double>(differ.size());
    std::string list;
    for (const auto& x : differ) list += (list.empty() ? "" : ", ") + x;
    f.verdict = who(a, o) + " under " + label(c) + ": real time minus virtual time " +
                (differ.empty() ? std::string("includes 0 at every B (no evidence the clocks differ)")
                                : "excludes 0 at B = " + list + " (" + std::to_string(differ.size()) + " of " +
                                      std::to_string(nb_) + " B)");
    out_.findings.push_back(f);
  }

  // B_ref per clock and how often the resamples agree.
  void reference(std::size_t a, int o, int c) {
    const int bv = ref_full(a, o, c), br = ref_full(a, o, c + k_);
    std::size_t same = 0;
    for (Eigen::Index r = 0; r < m_.rows(); ++r) {
      auto at = [&](std::size_t cc) { return m(r, cc); };
      same += ref(a, o, c, at) == ref(a, o, c + k_, at);
    }
    ClockFinding f = finding(a, o, c, "reference");
    f.virtual_value = d_.bs[static_cast<std::size_t>(bv)];
    f.realtime_value = d_.bs[static_cast<std::size_t>(br)];
    f.agreement = static_cast<double>(same) / static_cast<double>(m_.rows());
    f.verdict = who(a, o) + " under " + label(c) + ": B_ref " +
                (bv == br ? std::to_string(d_.bs[static_cast<std::size_t>(bv)]) + " in both clocks"
                          : std::to_string(d_.bs[static_cast<std::size_t>(bv)]) + " in virtual time, " +
                                std::to_string(d_.bs[static_cast<std::size_t>(br)]) + " in real time") +
                " (the same B in " + fmt(100.0 * f.agreement, "%.0f") + " % of the resamples)";
    out_.findings.push_back(f);
  }

  // Does the reference move from the reference channel to channel c, in each clock?
  void moves(std::size_t a, int o, int c) {
    const int v0 = d_.bs[static_cast<std::size_t>(ref_full(a, o, 0))];
    const int vc = d_.bs[static_cast<std::size_t>(ref_full(a, o, c))];
    const int r0 = d_.bs[static_cast<std::size_t>(ref_full(a, o, k_))];
    const int rc = d_.bs[static_cast<std::size_t>(ref_full(a, o, c + k_))];
    const bool mv = v0 != vc, mr = r0 != rc;
    auto from_to = [](int x, int y) { return "from " + std::to_string(x) + " to " + std::to_string(y); };
    std::string v;
    if (mv && mr && v0 == r0 && vc == rc)
      v = "B_ref moves " + from_to(v0, vc) + " under " + label(c) + " in both clocks";
    else if (mv && mr)
      v = "B_ref moves under " + label(c) + " in both clocks: " + from_to(v0, vc) + " in virtual time, " +
          from_to(r0, rc) + " in real time";
    else if (mv)
      v = "B_ref moves " + from_to(v0, vc) + " under " + label(c) + " only in virtual time (real time: " +
          std::to_string(r0) + " under both)";
    else if (mr)
      v = "B_ref moves " + from_to(r0, rc) + " under " + label(c) + " only in real time (virtual time: " +
          std::to_string(v0) + " under both)";
    else if (v0 == r0)
      v = "B_ref stays at " + std::to_string(v0) + " under " + label(c) + " in both clocks";
    else
      v = "B_ref does not move under " + label(c) + " in either clock (virtual time " + std::to_string(v0) +
          ", real time " + std::to_string(r0) + ")";
    ClockFinding f = finding(a, o, c, "reference_moves");
    f.virtual_value = mv ? 1.0 : 0.0;
    f.realtime_value = mr ? 1.0 : 0.0;
    f.verdict = who(a, o) + ": " + v;
    out_.findings.push_back(f);
  }

  // A cost in percent per clock (v and r give it from the means `at` of virtual and real time) and
  // real time minus virtual time with its interval: a finding whose verdict starts with `what`.
  template <class V, class R>
  void cost_finding(ClockFinding f, const std::string& what, V&& v, R&& r) {
    f.virtual_value = v([&](std::size_t cc) { return mu(cc); });
    f.realtime_value = r([&](std::size_t cc) { return mu(cc); });
    f.diff = boot([&](auto at) { return r(at) - v(at); });
    f.verdict = what + " = " + fmt(f.virtual_value, "%+.2f") + " % virtual, " + fmt(f.realtime_value, "%+.2f") +
                " % real time; difference " + ci(f.diff, "%+.2f") +
                (excludes_zero(f.diff) ? ": the clocks differ" : ": no evidence the clocks differ");
    out_.findings.push_back(std::move(f));
  }

  // R(a, o, c) per clock (each clock's own references, fixed) and the difference; for J_sum also the
  // J_max consequence of those references (for J_max's own references it is R itself).
  void transfer(std::size_t a, int o, int c) {
    const auto bi_v = static_cast<std::size_t>(ref_full(a, o, 0)), bl_v = static_cast<std::size_t>(ref_full(a, o, c));
    const auto bi_r = static_cast<std::size_t>(ref_full(a, o, k_)),
               bl_r = static_cast<std::size_t>(ref_full(a, o, c + k_));
    // the ratio of objective m under c at the two references of each clock
    auto at_refs = [&](int m, int off, std::size_t bi, std::size_t bl) {
      return [this, a, c, m, off, bi, bl](auto at) {
        return pct_ratio(at(col(a, c + off, m, bi)), at(col(a, c + off, m, bl)));
      };
    };
    cost_finding(finding(a, o, c, "communication_transfer"), who(a, o) + ": R under " + label(c),
                 at_refs(o, 0, bi_v, bl_v), at_refs(o, k_, bi_r, bl_r));
    if (o == kJSum)
      cost_finding(finding(a, kJSum, c, "jmax_consequence"),
                   d_.allocators[a] + ": J_max consequence of the J_sum references under " + label(c),
                   at_refs(kJMax, 0, bi_v, bl_v), at_refs(kJMax, k_, bi_r, bl_r));
  }

  // T(a) under the reference channel per clock and the difference.
  void objective_transfer(std::size_t a) {
    auto t = [&](int ch) {
      const auto bs = static_cast<std::size_t>(ref_full(a, kJSum, ch)), bm = static_cast<std::size_t>(ref_full(a, kJMax, ch));
      return [this, a, ch, bs, bm](auto at) { return pct_ratio(at(col(a, ch, kJMax, bs)), at(col(a, ch, kJMax, bm))); };
    };
    cost_finding(finding(a, kJMax, 0, "objective_transfer"), d_.allocators[a] + ": T under " + label(0), t(0), t(k_));
  }

  // Cross-fitting per clock: section 4's rows (communication per (a, o, lossy c), objective transfer
  // over all B and over B != 1), each computed in both clocks on the same folds. The folds come from
  // section 4's stream (`crossfit/<set>/<r>`), so on the same scenarios the virtual penalties are
  // section 4's.
  void crossfit() {
    const std::size_t n = s_.n();
    if (n < static_cast<std::size_t>(opt_.folds)) {
      out_.notes.push_back(d_.allocators.front() + ": cross-fitting per clock skipped for scenario set '" + s_.name + "': " +
                           std::to_string(n) + " scenarios < " + std::to_string(opt_.folds) + " folds");
      return;
    }
    const int reps = n == static_cast<std::size_t>(opt_.folds) ? 1 : opt_.reps;  // leave-one-out: once
    const std::size_t first = out_.crossfit.size();
    std::vector<std::size_t> alloc;  // per row: its allocator's index
    for (std::size_t a = 0; a < d_.allocators.size(); ++a) {
      for (int o : {kJSum, kJMax})
        for (int c = 1; c < k_; ++c) out_.crossfit.push_back(cf_row(a, "communication", o, c, reps));
      out_.crossfit.push_back(cf_row(a, "objective", kJMax, kIdeal, reps));
      if (nb_ >= 2) out_.crossfit.push_back(cf_row(a, "objective_excl_B1", kJMax, kIdeal, reps));
      alloc.resize(out_.crossfit.size() - first, a);
    }
    const std::size_t rows = out_.crossfit.size() - first;
    std::vector<std::array<std::vector<double>, 2>> pen(rows);  // per row and clock: penalty per repetition
    const auto K = static_cast<std::size_t>(opt_.folds);
    for (int rep = 1; rep <= reps; ++rep) {
      const Eigen::MatrixXd fold_sum = fold_sums(
          s_.y, make_folds(n, opt_.folds, derive_seed(opt_.seed, "crossfit/" + s_.name + "/" + std::to_string(rep))));
      const Eigen::RowVectorXd total = fold_sum.colwise().sum();
      std::vector<std::array<double, 2>> sum(rows, {0.0, 0.0});
      for (std::size_t k = 0; k < K; ++k) {
        const Eigen::RowVectorXd train = total - fold_sum.row(static_cast<Eigen::Index>(k));
        const Eigen::RowVectorXd hk = fold_sum.row(static_cast<Eigen::Index>(k));
        for (std::size_t i = 0; i < rows; ++i)
          for (int q : {0, 1}) sum[i][static_cast<std::size_t>(q)] += held_out(out_.crossfit[first + i], alloc[i], q * k_, train, hk);
      }
      for (std::size_t i = 0; i < rows; ++i)
        for (std::size_t q : {0u, 1u}) pen[i][q].push_back(sum[i][q] / static_cast<double>(K));
    }
    for (std::size_t i = 0; i < rows; ++i) {
      ClockCrossfitRow& r = out_.crossfit[first + i];
      std::vector<double> diff(pen[i][0].size());
      for (std::size_t j = 0; j < diff.size(); ++j) diff[j] = pen[i][1][j] - pen[i][0][j];
      r.virtual_penalty = over_reps(pen[i][0]);
      r.realtime_penalty = over_reps(pen[i][1]);
      r.diff = over_reps(diff);
      const std::size_t a = alloc[i];
      ClockFinding f = finding(a, r.objective, r.channel, "crossfit");
      f.virtual_value = r.virtual_penalty.est;
      f.realtime_value = r.realtime_penalty.est;
      f.diff = r.diff;
      const std::string what = r.analysis == "communication"
                                   ? who(a, r.objective) + ": out-of-fold R under " + label(r.channel)
                                   : r.allocator + ": out-of-fold T under " + label(kIdeal) +
                                         (r.analysis == "objective_excl_B1" ? " (B != 1)" : "");
      f.verdict = what + " = " + fmt(f.virtual_value, "%+.2f") + " % virtual, " + fmt(f.realtime_value, "%+.2f") +
                  " % real time; difference " + ci(r.diff, "%+.2f") + " over " + std::to_string(r.reps) + " x " +
                  std::to_string(r.folds) + "-fold splits";
      out_.findings.push_back(f);
    }
  }

  ClockCrossfitRow cf_row(std::size_t a, const char* analysis, int o, int c, int reps) const {
    ClockCrossfitRow r;
    r.set = s_.name;
    r.allocator = d_.allocators[a];
    r.analysis = analysis;
    r.objective = o;
    r.channel = c;
    r.reps = reps;
    r.folds = opt_.folds;
    return r;
  }

  // Section 4's held-out value of row r (allocator a) in the clock whose channels start at `off` (0 virtual, K real
  // time): references selected on the training sums, the ratio evaluated on the held-out sums.
  double held_out(const ClockCrossfitRow& r, std::size_t a, int off, const Eigen::RowVectorXd& train,
                  const Eigen::RowVectorXd& hk) const {
    auto best = [&](int ch, int o, const std::vector<char>& allowed) {
      const Eigen::VectorXd v =
          train.segment(static_cast<Eigen::Index>(col(a, ch, o, 0)), static_cast<Eigen::Index>(nb_)).transpose();
      return static_cast<std::size_t>(argmin_first(v, allowed));
    };
    auto h = [&](int ch, int o, std::size_t b) { return hk(static_cast<Eigen::Index>(col(a, ch, o, b))); };
    if (r.analysis == "communication") {
      const std::size_t bi = best(off, r.objective, all_b_), bl = best(off + r.channel, r.objective, all_b_);
      return pct_ratio(h(off + r.channel, r.objective, bi), h(off + r.channel, r.objective, bl));
    }
    const auto& allowed = r.analysis == "objective" ? all_b_ : no_b1_;
    const std::size_t bs = best(off, kJSum, allowed), bm = best(off, kJMax, allowed);
    return pct_ratio(h(off, kJMax, bs), h(off, kJMax, bm));
  }

  static Interval over_reps(const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    const auto [lo, hi] = percentiles(v, 0.025, 0.975);
    return Interval{sum / static_cast<double>(v.size()), lo, hi};
  }

  const Dataset& d_;
  const SetData& s_;
  const Options& opt_;
  ClockComparison& out_;
  const int k_;  // channels per clock
  const std::size_t nb_;
  const std::vector<char> all_b_;
  std::vector<char> no_b1_;
  Eigen::VectorXd mu_;
  Eigen::MatrixXd m_;
};

}  // namespace

void compare_clocks(const Dataset& d, const Options& opt, Results& res) {
  if (!opt.clocks) return;
  for (const auto& clock : realtime_clocks(d)) {
    ClockComparison cmp;
    cmp.clock = clock;
    cmp.channels = d.channel_labels;
    // Each allocator on its own scenarios: the comparison never pairs two allocators, so a trial left
    // out of one allocator's conditions (missed or failed) leaves its scenario out of that allocator's
    // comparison only.
    for (const auto& alloc : d.allocators) {
      Options o = opt;
      o.channels = d.channel_labels;
      for (const auto& l : d.channel_labels) o.channels.push_back(l + "@" + clock);
      o.drop_unpaired = true;  // a trial left out of one clock leaves its scenario out of the comparison
      o.primary_set = d.sets.front().name;
      o.primary_set_named = true;
      o.only_allocators = {alloc};
      Dataset two;
      try {
        std::ifstream in(d.source, std::ios::binary);
        if (!in) throw AnalysisInputError("cannot open " + d.source);
        two = parse_dataset(in, d.source, o);
      } catch (const AnalysisInputError& e) {
        res.warnings.push_back("clocks side by side: " + alloc + " in virtual time and " + clock +
                               " not compared: " + e.what());
        continue;
      }
      cmp.missed_excluded += two.stats.excluded_missed;
      for (const auto& w : two.warnings)
        if (w.rfind("--drop-unpaired", 0) == 0)
          cmp.notes.push_back(alloc + ": " + w.substr(std::string("--drop-unpaired: ").size()));
      for (const auto& s : two.sets) {
        cmp.scenarios.push_back({s.name, alloc, s.n()});
        if (s.n() == 0) {
          cmp.notes.push_back(alloc + ": scenario set '" + s.name + "': no scenario under both clocks; not compared");
          continue;
        }
        SetComparison(two, s, opt, cmp).run(&s == &two.sets.front());
      }
    }
    res.clocks.push_back(std::move(cmp));
  }
}

}  // namespace mrtb::analysis
