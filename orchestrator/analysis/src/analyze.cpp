// The statistics of `mrtb analyze` (docs/analysis.md).
#include "mrtb/analysis/analysis.hpp"
#include "mrtb/analysis/stats.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <tuple>

namespace mrtb::analysis {

namespace {

Interval interval_of(double est, const std::vector<double>& boot) {
  const auto [lo, hi] = percentiles(boot, 0.025, 0.975);
  return Interval{est, lo, hi};
}

struct SetContext {
  const Dataset& d;
  const SetData& s;
  Eigen::VectorXd mu;  // full-sample means per column
  Eigen::MatrixXd m;   // resample means: resamples x columns

  std::size_t col(std::size_t a, int c, int met, std::size_t b) const { return d.col(a, c, met, b); }

  Eigen::VectorXd means(std::size_t a, int c, int met) const {
    return mu.segment(static_cast<Eigen::Index>(col(a, c, met, 0)), static_cast<Eigen::Index>(d.nb()));
  }

  Interval ratio(std::size_t num, std::size_t den) const {
    const double est = pct_ratio(mu(static_cast<Eigen::Index>(num)), mu(static_cast<Eigen::Index>(den)));
    std::vector<double> boot(static_cast<std::size_t>(m.rows()));
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      boot[static_cast<std::size_t>(r)] =
          pct_ratio(m(r, static_cast<Eigen::Index>(num)), m(r, static_cast<Eigen::Index>(den)));
    return interval_of(est, boot);
  }

  Interval mean(std::size_t c) const {
    const auto ci = static_cast<Eigen::Index>(c);
    std::vector<double> boot(m.col(ci).data(), m.col(ci).data() + m.rows());
    return interval_of(mu(ci), boot);
  }
};

// The statistics of one scenario set, in the order they are appended to the results.
class SetAnalysis {
 public:
  SetAnalysis(const Dataset& d, const Options& opt, const SetData& s, bool is_primary, Results& res)
      : d_(d),
        opt_(opt),
        s_(s),
        is_primary_(is_primary),
        res_(res),
        ctx_{d, s, (s.y.colwise().sum().transpose() / static_cast<double>(s.n())).eval(), {}},
        n_(s.n()),
        nb_(d.nb()),
        na_(d.allocators.size()),
        nch_(d.nch()),
        nl_(static_cast<std::size_t>(nch_ - 1)),
        all_b_(nb_, 1),
        no_b1_(nb_, 1) {
    no_b1_[0] = 0;
  }

  // One shared set of resamples for every statistic of this scenario set.
  void resample() {
    const auto R = static_cast<std::size_t>(opt_.resamples);
    ctx_.m.resize(static_cast<Eigen::Index>(R), s_.y.cols());
    Rng rng(derive_seed(opt_.seed, "bootstrap/" + s_.name));
    // The set's baselines side by side: the same count vectors give their resampled sums and counts.
    for (std::size_t k = 0; k < d_.baselines.size(); ++k)
      if (d_.baselines[k].set == s_.name && d_.baselines[k].y.rows() == static_cast<Eigen::Index>(n_))
        base_.push_back(k);
    Eigen::MatrixXd yb(static_cast<Eigen::Index>(n_), static_cast<Eigen::Index>(base_.size() * (kMetrics + 1)));
    for (std::size_t j = 0; j < base_.size(); ++j)
      yb.middleCols(static_cast<Eigen::Index>(j * (kMetrics + 1)), kMetrics + 1) = d_.baselines[base_[j]].y;
    base_m_.resize(static_cast<Eigen::Index>(R), yb.cols());
    for (std::size_t r0 = 0; r0 < R; r0 += kBootstrapChunk) {
      const std::size_t len = std::min(kBootstrapChunk, R - r0);
      const Eigen::MatrixXd w = bootstrap_counts(rng, n_, len);
      ctx_.m.middleRows(static_cast<Eigen::Index>(r0), static_cast<Eigen::Index>(len)).noalias() =
          (w * s_.y) / static_cast<double>(n_);
      if (!base_.empty())
        base_m_.middleRows(static_cast<Eigen::Index>(r0), static_cast<Eigen::Index>(len)).noalias() = w * yb;
    }
  }

  // Bound-free baselines: their means' intervals, and each against every allocator at its reference B
  // (held fixed) under the same channel and objective; after references().
  void baselines() {
    const auto R = static_cast<std::size_t>(ctx_.m.rows());
    for (std::size_t j = 0; j < base_.size(); ++j) {
      const BaselineRow& b = d_.baselines[base_[j]];
      const auto c0 = static_cast<Eigen::Index>(j * (kMetrics + 1));
      const auto have = c0 + kMetrics;
      BaselineStatRow st;
      st.set = b.set;
      st.allocator = b.allocator;
      st.channel = b.channel;
      st.n = b.n;
      // resample r's mean of metric m: the drawn scenarios it has (a resample drawing none: NaN, dropped)
      auto boot_mean = [&](Eigen::Index r, int m) {
        const double cnt = base_m_(r, have);
        return cnt > 0.0 ? base_m_(r, c0 + m) / cnt : kNaN;
      };
      for (int m = 0; m < kMetrics; ++m) {
        std::vector<double> boot(R);
        for (std::size_t r = 0; r < R; ++r) boot[r] = boot_mean(static_cast<Eigen::Index>(r), m);
        st.mean[static_cast<std::size_t>(m)] = interval_of(b.mean[static_cast<std::size_t>(m)], boot);
      }
      res_.baselines.push_back(st);
      if (b.n != n_) continue;  // unpaired: some scenario of the set is missing
      for (std::size_t a = 0; a < na_; ++a)
        for (int o : {kJSum, kJMax}) {
          const ReferenceRow* rr = nullptr;
          for (const auto& x : res_.references)
            if (x.set == s_.name && x.allocator == d_.allocators[a] && x.objective == o && x.channel == b.channel)
              rr = &x;
          if (!rr) continue;
          const auto bi = static_cast<std::size_t>(std::find(d_.bs.begin(), d_.bs.end(), rr->b_ref) - d_.bs.begin());
          const auto col = static_cast<Eigen::Index>(ctx_.col(a, b.channel, o, bi));
          BaselineComparisonRow cr;
          cr.set = s_.name;
          cr.baseline = b.allocator;
          cr.allocator = d_.allocators[a];
          cr.objective = o;
          cr.channel = b.channel;
          cr.b_ref = rr->b_ref;
          cr.mean_baseline = b.mean[static_cast<std::size_t>(o)];
          cr.mean_at_ref = ctx_.mu(col);
          std::vector<double> boot(R);
          for (std::size_t r = 0; r < R; ++r)
            boot[r] = pct_ratio(boot_mean(static_cast<Eigen::Index>(r), o), ctx_.m(static_cast<Eigen::Index>(r), col));
          cr.d = interval_of(pct_ratio(cr.mean_baseline, cr.mean_at_ref), boot);
          res_.baseline_vs.push_back(cr);
        }
    }
  }

  // Means and Q(B).
  void q_values() {
    for (std::size_t a = 0; a < na_; ++a)
      for (int o : {kJSum, kJMax})
        for (int c = 0; c < nch_; ++c)
          for (std::size_t b = 0; b < nb_; ++b) {
            QRow q;
            q.set = s_.name;
            q.allocator = d_.allocators[a];
            q.objective = o;
            q.channel = c;
            q.b = d_.bs[b];
            q.n = n_;
            q.mean = ctx_.mu(static_cast<Eigen::Index>(ctx_.col(a, c, o, b)));
            q.q = ctx_.ratio(ctx_.col(a, c, o, b), ctx_.col(a, c, o, 0));
            res_.q.push_back(q);
          }
  }

  // Workload Gini.
  void gini() {
    for (std::size_t a = 0; a < na_; ++a)
      for (int g : {kGiniTargets, kGiniSteps})
        for (int c = 0; c < nch_; ++c)
          for (std::size_t b = 0; b < nb_; ++b) {
            GiniRow gr;
            gr.set = s_.name;
            gr.allocator = d_.allocators[a];
            gr.measure = g;
            gr.channel = c;
            gr.b = d_.bs[b];
            gr.n = n_;
            gr.mean = ctx_.mean(ctx_.col(a, c, g, b));
            res_.gini.push_back(gr);
          }
  }

  // References; `primary_ref` holds the primary set's, for the sensitivity comparison.
  void references(std::map<std::tuple<std::size_t, int, int>, int>& primary_ref) {
    for (std::size_t a = 0; a < na_; ++a)
      for (int o : {kJSum, kJMax})
        for (int c = 0; c < nch_; ++c) {
          ReferenceRow rr = reference(a, o, c);
          if (is_primary_) {
            primary_ref[{a, o, c}] = rr.b_ref;
            rr.primary_b_ref = rr.b_ref;
          } else {
            rr.primary_b_ref = primary_ref.at({a, o, c});
            rr.moved = rr.b_ref != rr.primary_b_ref;
          }
          res_.references.push_back(rr);
        }
  }

  // Objective transfer under the ideal channel.
  void objective_transfer() {
    for (std::size_t a = 0; a < na_; ++a)
      for (bool excl : {false, true}) {
        if (excl && nb_ < 2) {
          if (a == 0) res_.warnings.push_back("objective transfer excluding B = 1 skipped: only B = 1 was tested");
          continue;
        }
        const auto& allowed = excl ? no_b1_ : all_b_;
        const int bs_ = ref_of(a, kJSum, kIdeal, allowed), bm = ref_of(a, kJMax, kIdeal, allowed);
        ObjectiveTransferRow t;
        t.set = s_.name;
        t.allocator = d_.allocators[a];
        t.excl_b1 = excl;
        t.b_jsum = d_.bs[static_cast<std::size_t>(bs_)];
        t.b_jmax = d_.bs[static_cast<std::size_t>(bm)];
        const std::size_t num = ctx_.col(a, kIdeal, kJMax, static_cast<std::size_t>(bs_)),
                          den = ctx_.col(a, kIdeal, kJMax, static_cast<std::size_t>(bm));
        t.jmax_at_jsum_ref = ctx_.mu(static_cast<Eigen::Index>(num));
        t.jmax_at_jmax_ref = ctx_.mu(static_cast<Eigen::Index>(den));
        t.t = ctx_.ratio(num, den);
        res_.objective_transfer.push_back(t);
      }
  }

  // Communication transfer: per allocator, objective and lossy channel l (order a, o, l).
  void comm_transfer() {
    for (std::size_t a = 0; a < na_; ++a)
      for (int o : {kJSum, kJMax})
        for (int l = 1; l < nch_; ++l) {
          const int bi = ref_of(a, o, kIdeal, all_b_), bl = ref_of(a, o, l, all_b_);
          CommTransferRow t;
          t.set = s_.name;
          t.allocator = d_.allocators[a];
          t.objective = o;
          t.channel = l;
          t.b_ideal = d_.bs[static_cast<std::size_t>(bi)];
          t.b_loss = d_.bs[static_cast<std::size_t>(bl)];
          const auto ubi = static_cast<std::size_t>(bi), ubl = static_cast<std::size_t>(bl);
          t.loss_at_b_ideal = ctx_.mu(static_cast<Eigen::Index>(ctx_.col(a, l, o, ubi)));
          t.loss_at_b_loss = ctx_.mu(static_cast<Eigen::Index>(ctx_.col(a, l, o, ubl)));
          t.r = ctx_.ratio(ctx_.col(a, l, o, ubi), ctx_.col(a, l, o, ubl));
          t.r_reselected = reselected_r(a, o, l, t.r.est);
          t.jmax_at_b_ideal = ctx_.mu(static_cast<Eigen::Index>(ctx_.col(a, l, kJMax, ubi)));
          t.jmax_at_b_loss = ctx_.mu(static_cast<Eigen::Index>(ctx_.col(a, l, kJMax, ubl)));
          t.jmax_consequence = ctx_.ratio(ctx_.col(a, l, kJMax, ubi), ctx_.col(a, l, kJMax, ubl));
          res_.comm_transfer.push_back(t);
        }
  }

  // Crossover (channel sweep): per (a, o), the first channel (in severity order) at which the
  // reference leaves the reference channel's, and at which R exceeds the threshold; in every resample
  // the references are re-selected from the resampled means.
  void crossover() {
    const auto R = static_cast<std::size_t>(ctx_.m.rows());
    for (std::size_t a = 0; a < na_; ++a)
      for (int o : {kJSum, kJMax}) {
        const auto full = first_events(a, o, [&](std::size_t col) { return ctx_.mu(static_cast<Eigen::Index>(col)); });
        std::vector<int> boot_first(R), boot_second(R);
        for (std::size_t r = 0; r < R; ++r) {
          const auto ev = first_events(a, o, [&](std::size_t col) {
            return ctx_.m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(col));
          });
          boot_first[r] = ev.first;
          boot_second[r] = ev.second;
        }
        res_.crossover.push_back(crossover_row(a, o, false, full.first, boot_first));
        res_.crossover.push_back(crossover_row(a, o, true, full.second, boot_second));
      }
  }

  // Cross-fitting: `opt.reps` repetitions of K-fold selection on the training folds and evaluation on
  // the held-out fold.
  void crossfit() {
    if (n_ < static_cast<std::size_t>(opt_.folds)) {
      res_.warnings.push_back("cross-fitting skipped for scenario set '" + s_.name + "': " + std::to_string(n_) +
                              " scenarios < " + std::to_string(opt_.folds) + " folds");
      return;
    }
    // As many folds as scenarios is leave-one-out: every repetition has the same split (the folds only
    // come in another order) and the same penalty, so it is computed once and said so.
    const bool leave_one_out = n_ == static_cast<std::size_t>(opt_.folds);
    const int reps = leave_one_out ? 1 : opt_.reps;
    if (leave_one_out && opt_.reps > 1)
      res_.warnings.push_back("cross-fitting of scenario set '" + s_.name + "': " + std::to_string(n_) +
                              " scenarios in as many folds is leave-one-out, the same split in every repetition: "
                              "computed once (1 repetition, not " +
                              std::to_string(opt_.reps) +
                              "), so its interval is that one value; fewer --folds "
                              "give repetitions that differ");
    first_cf_ = res_.crossfit.size();
    crossfit_rows(reps);
    for (int rep = 1; rep <= reps; ++rep) crossfit_repetition(rep);
    for (std::size_t i = first_cf_; i < res_.crossfit.size(); ++i) {
      auto& r = res_.crossfit[i];
      double sum = 0.0;
      for (double x : r.rep_penalty) sum += x;
      r.mean = sum / static_cast<double>(r.rep_penalty.size());
      std::tie(r.lo, r.hi) = percentiles(r.rep_penalty, 0.025, 0.975);
    }
  }

 private:
  int ref_of(std::size_t a, int o, int c, const std::vector<char>& allowed) const {
    return argmin_first(ctx_.means(a, c, o), allowed);
  }

  // R(a, o, l) with both references chosen again from each resample's means: its interval carries the
  // uncertainty of selecting B_ref (held fixed in `ctx_.ratio`), and R >= 0 in every resample.
  Interval reselected_r(std::size_t a, int o, int l, double est) const {
    const auto ci = static_cast<Eigen::Index>(ctx_.col(a, kIdeal, o, 0)),
               cl = static_cast<Eigen::Index>(ctx_.col(a, l, o, 0)), nb = static_cast<Eigen::Index>(nb_);
    std::vector<double> boot(static_cast<std::size_t>(ctx_.m.rows()));
    Eigen::VectorXd vi(nb), vl(nb);
    for (Eigen::Index r = 0; r < ctx_.m.rows(); ++r) {
      vi = ctx_.m.row(r).segment(ci, nb).transpose();
      vl = ctx_.m.row(r).segment(cl, nb).transpose();
      const int bi = argmin_first(vi, all_b_), bl = argmin_first(vl, all_b_);
      boot[static_cast<std::size_t>(r)] = pct_ratio(vl(bi), vl(bl));
    }
    return interval_of(est, boot);
  }

  // The reference of (a, o, c) with its ties and bootstrap stability.
  ReferenceRow reference(std::size_t a, int o, int c) const {
    const Eigen::VectorXd mv = ctx_.means(a, c, o);
    const int b = argmin_first(mv, all_b_);
    ReferenceRow rr;
    rr.set = s_.name;
    rr.allocator = d_.allocators[a];
    rr.objective = o;
    rr.channel = c;
    rr.b_ref = d_.bs[static_cast<std::size_t>(b)];
    rr.mean_at_ref = mv(b);
    for (std::size_t j = 0; j < nb_; ++j)
      if (static_cast<int>(j) != b && mv(static_cast<Eigen::Index>(j)) == mv(b)) rr.tied.push_back(d_.bs[j]);
    std::size_t same = 0;
    const auto c0 = static_cast<Eigen::Index>(ctx_.col(a, c, o, 0));
    Eigen::VectorXd row(static_cast<Eigen::Index>(nb_));
    for (Eigen::Index r = 0; r < ctx_.m.rows(); ++r) {
      row = ctx_.m.row(r).segment(c0, static_cast<Eigen::Index>(nb_)).transpose();
      if (argmin_first(row, all_b_) == b) ++same;
    }
    rr.stability = static_cast<double>(same) / static_cast<double>(ctx_.m.rows());
    rr.primary = is_primary_;
    return rr;
  }

  // The first channel index (or nch = not reached) of both crossover events, for the means per column
  // that `mean_at` gives.
  template <class MeanAt>
  std::pair<int, int> first_events(std::size_t a, int o, MeanAt&& mean_at) const {
    std::pair<int, int> ev{nch_, nch_};
    Eigen::VectorXd mv(static_cast<Eigen::Index>(nb_));
    auto ref_in = [&](int c) {
      for (std::size_t b = 0; b < nb_; ++b) mv(static_cast<Eigen::Index>(b)) = mean_at(ctx_.col(a, c, o, b));
      return argmin_first(mv, all_b_);
    };
    const int b0 = ref_in(kIdeal);
    for (int c = 1; c < nch_ && (ev.first == nch_ || ev.second == nch_); ++c) {
      const int bc = ref_in(c);
      if (ev.first == nch_ && bc != b0) ev.first = c;
      const double rr = pct_ratio(mean_at(ctx_.col(a, c, o, static_cast<std::size_t>(b0))),
                                  mean_at(ctx_.col(a, c, o, static_cast<std::size_t>(bc))));
      if (ev.second == nch_ && std::isfinite(rr) && rr > opt_.crossover_threshold_pct) ev.second = c;
    }
    return ev;
  }

  // The crossover row of one event: `c_full` the full-sample first channel, `v` the resampled ones.
  CrossoverRow crossover_row(std::size_t a, int o, bool r_above, int c_full, std::vector<int> v) const {
    const auto R = v.size();
    CrossoverRow x;
    x.set = s_.name;
    x.allocator = d_.allocators[a];
    x.objective = o;
    x.kind = r_above ? "R_above_threshold" : "reference_moves";
    if (r_above) x.threshold_pct = opt_.crossover_threshold_pct;
    x.channel = c_full < nch_ ? c_full : -1;
    x.level = c_full < nch_ ? d_.severity[static_cast<std::size_t>(c_full)] : kNaN;
    std::vector<std::size_t> count(static_cast<std::size_t>(nch_), 0);
    std::size_t reached = 0;
    for (int c : v)
      if (c < nch_) {
        ++reached;
        ++count[static_cast<std::size_t>(c)];
      }
    x.level_share.assign(static_cast<std::size_t>(nch_), 0.0);
    for (std::size_t c = 0; c < count.size(); ++c)
      x.level_share[c] = static_cast<double>(count[c]) / static_cast<double>(R);
    x.reached_share = static_cast<double>(reached) / static_cast<double>(R);
    std::sort(v.begin(), v.end());
    // type-1 quantile (inverse empirical distribution): the smallest value with F >= p
    auto q1 = [&](double p) {
      std::size_t k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(R)));
      k = k == 0 ? 0 : k - 1;
      const int c = v[std::min(k, R - 1)];
      return c < nch_ ? d_.severity[static_cast<std::size_t>(c)] : kNaN;
    };
    x.lo = q1(0.025);
    x.hi = q1(0.975);
    return x;
  }

  // The cross-fitting rows, with their full-sample statistics. Row layout per allocator: comm (J_sum,
  // l = 1..), comm (J_max, l = 1..), objective, objective_excl_B1 (if nb >= 2).
  void crossfit_rows(int reps) {
    auto cf_row = [&](std::size_t a, const std::string& analysis, int o, double full, int channel) {
      CrossfitRow r;
      r.set = s_.name;
      r.allocator = d_.allocators[a];
      r.analysis = analysis;
      r.objective = o;
      r.reps = reps;
      r.folds = opt_.folds;
      r.full_sample = full;
      r.channel = channel;
      return r;
    };
    n_comm_ = 2 * nl_;
    per_alloc_ = n_comm_ + (nb_ >= 2 ? 2 : 1);
    for (std::size_t a = 0; a < na_; ++a) {
      const auto* ct = &res_.comm_transfer[res_.comm_transfer.size() - n_comm_ * na_ + n_comm_ * a];
      for (std::size_t k = 0; k < n_comm_; ++k)
        res_.crossfit.push_back(cf_row(a, "communication", ct[k].objective, ct[k].r.est, ct[k].channel));
      const std::size_t per_ot = nb_ >= 2 ? 2 : 1;
      const auto* ot = &res_.objective_transfer[res_.objective_transfer.size() - per_ot * na_ + per_ot * a];
      res_.crossfit.push_back(cf_row(a, "objective", -1, ot[0].t.est, kIdeal));
      if (nb_ >= 2) res_.crossfit.push_back(cf_row(a, "objective_excl_B1", -1, ot[1].t.est, kIdeal));
    }
  }

  // One repetition: the folds, a selection and a held-out value per fold and row, the repetition's
  // penalty per row.
  void crossfit_repetition(int rep) {
    const auto K = static_cast<std::size_t>(opt_.folds);
    std::vector<std::vector<double>> held(res_.crossfit.size() - first_cf_);
    const Eigen::MatrixXd fold_sum = fold_sums(
        s_.y, make_folds(n_, opt_.folds, derive_seed(opt_.seed, "crossfit/" + s_.name + "/" + std::to_string(rep))));
    const Eigen::RowVectorXd total = fold_sum.colwise().sum();
    for (std::size_t k = 0; k < K; ++k) {
      const Eigen::RowVectorXd train = total - fold_sum.row(static_cast<Eigen::Index>(k));
      const Eigen::RowVectorXd hk = fold_sum.row(static_cast<Eigen::Index>(k));
      for (std::size_t a = 0; a < na_; ++a) held_out_fold(a, train, hk, held);
    }
    for (std::size_t i = 0; i < held.size(); ++i) {
      double sum = 0.0;
      for (double x : held[i]) sum += x;
      res_.crossfit[first_cf_ + i].rep_penalty.push_back(sum / static_cast<double>(held[i].size()));
    }
  }

  // Allocator a in one fold: select on the training sums, evaluate on the held-out sums `hk`.
  void held_out_fold(std::size_t a, const Eigen::RowVectorXd& train, const Eigen::RowVectorXd& hk,
                     std::vector<std::vector<double>>& held) {
    auto seg = [&](const Eigen::RowVectorXd& v, int c, int o) -> Eigen::VectorXd {
      return v.segment(static_cast<Eigen::Index>(d_.col(a, c, o, 0)), static_cast<Eigen::Index>(nb_)).transpose();
    };
    auto hv = [&](int c, int o, int b) {
      return hk(static_cast<Eigen::Index>(d_.col(a, c, o, static_cast<std::size_t>(b))));
    };
    const std::size_t base = first_cf_ + a * per_alloc_;
    for (int o : {kJSum, kJMax}) {
      const int bi = argmin_first(seg(train, kIdeal, o), all_b_);
      for (int l = 1; l < nch_; ++l) {
        const int bl = argmin_first(seg(train, l, o), all_b_);
        const std::size_t k = static_cast<std::size_t>(o) * nl_ + static_cast<std::size_t>(l - 1);
        auto& row = res_.crossfit[base + k];
        ++row.selections[{d_.bs[static_cast<std::size_t>(bi)], d_.bs[static_cast<std::size_t>(bl)]}];
        held[base - first_cf_ + k].push_back(pct_ratio(hv(l, o, bi), hv(l, o, bl)));
      }
    }
    for (std::size_t v = 0; v + n_comm_ < per_alloc_; ++v) {
      const auto& allowed = v == 0 ? all_b_ : no_b1_;
      const int bs_ = argmin_first(seg(train, kIdeal, kJSum), allowed);
      const int bm = argmin_first(seg(train, kIdeal, kJMax), allowed);
      auto& row = res_.crossfit[base + n_comm_ + v];
      ++row.selections[{d_.bs[static_cast<std::size_t>(bs_)], d_.bs[static_cast<std::size_t>(bm)]}];
      held[base - first_cf_ + n_comm_ + v].push_back(pct_ratio(hv(kIdeal, kJMax, bs_), hv(kIdeal, kJMax, bm)));
    }
  }

  const Dataset& d_;
  const Options& opt_;
  const SetData& s_;
  const bool is_primary_;
  Results& res_;
  SetContext ctx_;
  const std::size_t n_, nb_, na_;
  const int nch_;
  const std::size_t nl_;  // lossy channels per allocator and objective
  const std::vector<char> all_b_;
  std::vector<char> no_b1_;
  std::size_t first_cf_ = 0, n_comm_ = 0, per_alloc_ = 0;  // cross-fitting row layout
  std::vector<std::size_t> base_;  // this set's baselines (indices into Dataset::baselines)
  Eigen::MatrixXd base_m_;         // resamples x (baselines * (kMetrics + 1)): sums and counts drawn
};

}  // namespace

Results analyze(const Dataset& d, const Options& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (opt.resamples < 1) throw AnalysisInputError("--resamples must be >= 1");
  if (opt.folds < 2) throw AnalysisInputError("--folds must be >= 2");
  if (opt.reps < 1) throw AnalysisInputError("--reps must be >= 1");
  if (d.bs.empty() || d.bs.front() != 1) throw AnalysisInputError(d.source + ": missing the B = 1 baseline");

  Results res;
  res.warnings = d.warnings;
  std::map<std::tuple<std::size_t, int, int>, int> primary_ref;
  for (std::size_t si = 0; si < d.sets.size(); ++si) {
    const bool is_primary = si == 0;
    SetAnalysis set(d, opt, d.sets[si], is_primary, res);
    set.resample();
    set.q_values();
    set.gini();
    set.references(primary_ref);
    set.baselines();
    set.objective_transfer();
    set.comm_transfer();
    if (is_primary && d.sweep()) set.crossover();
    if (is_primary) set.crossfit();  // primary set only
  }
  res.analysis_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace mrtb::analysis
