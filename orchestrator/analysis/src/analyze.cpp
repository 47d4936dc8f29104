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

constexpr std::size_t kChunk = 1000;  // resamples per count-matrix chunk

Interval interval_of(double est, const std::vector<double>& boot) {
  const auto [lo, hi] = percentiles(boot, 0.025, 0.975);
  return Interval{est, lo, hi};
}

double pct_ratio(double num, double den) {
  if (den == 0.0) return kNaN;
  return 100.0 * (num / den - 1.0);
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

}  // namespace

Results analyze(const Dataset& d, const Options& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (opt.resamples < 1) throw AnalysisInputError("--resamples must be >= 1");
  if (opt.folds < 2) throw AnalysisInputError("--folds must be >= 2");
  if (opt.reps < 1) throw AnalysisInputError("--reps must be >= 1");
  if (d.bs.empty() || d.bs.front() != 1) throw AnalysisInputError(d.source + ": missing the B = 1 baseline");

  Results res;
  res.warnings = d.warnings;
  const std::size_t nb = d.nb(), na = d.allocators.size();
  const int nch = d.nch();
  const auto nl = static_cast<std::size_t>(nch - 1);  // lossy channels per allocator and objective
  const std::vector<char> all_b(nb, 1);
  std::vector<char> no_b1(nb, 1);
  no_b1[0] = 0;
  // primary references, for the sensitivity comparison
  std::map<std::tuple<std::size_t, int, int>, int> primary_ref;

  for (std::size_t si = 0; si < d.sets.size(); ++si) {
    const SetData& s = d.sets[si];
    const bool is_primary = si == 0;
    const std::size_t n = s.n();
    SetContext ctx{d, s, (s.y.colwise().sum().transpose() / static_cast<double>(n)).eval(), {}};

    // One shared set of resamples for every statistic of this scenario set.
    const auto R = static_cast<std::size_t>(opt.resamples);
    ctx.m.resize(static_cast<Eigen::Index>(R), s.y.cols());
    Rng rng(derive_seed(opt.seed, "bootstrap/" + s.name));
    for (std::size_t r0 = 0; r0 < R; r0 += kChunk) {
      const std::size_t len = std::min(kChunk, R - r0);
      const Eigen::MatrixXd w = bootstrap_counts(rng, n, len);
      ctx.m.middleRows(static_cast<Eigen::Index>(r0), static_cast<Eigen::Index>(len)).noalias() =
          (w * s.y) / static_cast<double>(n);
    }

    // Means and Q(B).
    for (std::size_t a = 0; a < na; ++a)
      for (int o : {kJSum, kJMax})
        for (int c = 0; c < nch; ++c)
          for (std::size_t b = 0; b < nb; ++b) {
            QRow q;
            q.set = s.name;
            q.allocator = d.allocators[a];
            q.objective = o;
            q.channel = c;
            q.b = d.bs[b];
            q.n = n;
            q.mean = ctx.mu(static_cast<Eigen::Index>(ctx.col(a, c, o, b)));
            q.q = ctx.ratio(ctx.col(a, c, o, b), ctx.col(a, c, o, 0));
            res.q.push_back(q);
          }
    // Workload Gini.
    for (std::size_t a = 0; a < na; ++a)
      for (int g : {kGiniTargets, kGiniSteps})
        for (int c = 0; c < nch; ++c)
          for (std::size_t b = 0; b < nb; ++b) {
            GiniRow gr;
            gr.set = s.name;
            gr.allocator = d.allocators[a];
            gr.measure = g;
            gr.channel = c;
            gr.b = d.bs[b];
            gr.n = n;
            gr.mean = ctx.mean(ctx.col(a, c, g, b));
            res.gini.push_back(gr);
          }
    // References.
    auto ref_of = [&](std::size_t a, int o, int c, const std::vector<char>& allowed) {
      return argmin_first(ctx.means(a, c, o), allowed);
    };
    for (std::size_t a = 0; a < na; ++a)
      for (int o : {kJSum, kJMax})
        for (int c = 0; c < nch; ++c) {
          const Eigen::VectorXd mv = ctx.means(a, c, o);
          const int b = argmin_first(mv, all_b);
          ReferenceRow rr;
          rr.set = s.name;
          rr.allocator = d.allocators[a];
          rr.objective = o;
          rr.channel = c;
          rr.b_ref = d.bs[static_cast<std::size_t>(b)];
          rr.mean_at_ref = mv(b);
          for (std::size_t j = 0; j < nb; ++j)
            if (static_cast<int>(j) != b && mv(static_cast<Eigen::Index>(j)) == mv(b)) rr.tied.push_back(d.bs[j]);
          std::size_t same = 0;
          const auto c0 = static_cast<Eigen::Index>(ctx.col(a, c, o, 0));
          Eigen::VectorXd row(static_cast<Eigen::Index>(nb));
          for (Eigen::Index r = 0; r < ctx.m.rows(); ++r) {
            row = ctx.m.row(r).segment(c0, static_cast<Eigen::Index>(nb)).transpose();
            if (argmin_first(row, all_b) == b) ++same;
          }
          rr.stability = static_cast<double>(same) / static_cast<double>(ctx.m.rows());
          rr.primary = is_primary;
          if (is_primary) {
            primary_ref[{a, o, c}] = rr.b_ref;
            rr.primary_b_ref = rr.b_ref;
          } else {
            rr.primary_b_ref = primary_ref.at({a, o, c});
            rr.moved = rr.b_ref != rr.primary_b_ref;
          }
          res.references.push_back(rr);
        }
    // Objective transfer under the ideal channel.
    for (std::size_t a = 0; a < na; ++a)
      for (bool excl : {false, true}) {
        if (excl && nb < 2) {
          if (a == 0) res.warnings.push_back("objective transfer excluding B = 1 skipped: only B = 1 was tested");
          continue;
        }
        const auto& allowed = excl ? no_b1 : all_b;
        const int bs_ = ref_of(a, kJSum, kIdeal, allowed), bm = ref_of(a, kJMax, kIdeal, allowed);
        ObjectiveTransferRow t;
        t.set = s.name;
        t.allocator = d.allocators[a];
        t.excl_b1 = excl;
        t.b_jsum = d.bs[static_cast<std::size_t>(bs_)];
        t.b_jmax = d.bs[static_cast<std::size_t>(bm)];
        const std::size_t num = ctx.col(a, kIdeal, kJMax, static_cast<std::size_t>(bs_)),
                          den = ctx.col(a, kIdeal, kJMax, static_cast<std::size_t>(bm));
        t.jmax_at_jsum_ref = ctx.mu(static_cast<Eigen::Index>(num));
        t.jmax_at_jmax_ref = ctx.mu(static_cast<Eigen::Index>(den));
        t.t = ctx.ratio(num, den);
        res.objective_transfer.push_back(t);
      }
    // Communication transfer: per allocator, objective and lossy channel l (order a, o, l).
    for (std::size_t a = 0; a < na; ++a)
      for (int o : {kJSum, kJMax})
        for (int l = 1; l < nch; ++l) {
          const int bi = ref_of(a, o, kIdeal, all_b), bl = ref_of(a, o, l, all_b);
          CommTransferRow t;
          t.set = s.name;
          t.allocator = d.allocators[a];
          t.objective = o;
          t.channel = l;
          t.b_ideal = d.bs[static_cast<std::size_t>(bi)];
          t.b_loss = d.bs[static_cast<std::size_t>(bl)];
          const auto ubi = static_cast<std::size_t>(bi), ubl = static_cast<std::size_t>(bl);
          t.loss_at_b_ideal = ctx.mu(static_cast<Eigen::Index>(ctx.col(a, l, o, ubi)));
          t.loss_at_b_loss = ctx.mu(static_cast<Eigen::Index>(ctx.col(a, l, o, ubl)));
          t.r = ctx.ratio(ctx.col(a, l, o, ubi), ctx.col(a, l, o, ubl));
          t.jmax_at_b_ideal = ctx.mu(static_cast<Eigen::Index>(ctx.col(a, l, kJMax, ubi)));
          t.jmax_at_b_loss = ctx.mu(static_cast<Eigen::Index>(ctx.col(a, l, kJMax, ubl)));
          t.jmax_consequence = ctx.ratio(ctx.col(a, l, kJMax, ubi), ctx.col(a, l, kJMax, ubl));
          res.comm_transfer.push_back(t);
        }

    // Crossover (channel sweep, primary set): per (a, o), the first channel (in severity order) at which
    // the reference leaves the reference channel's, and at which R exceeds the threshold; in every
    // resample the references are re-selected from the resampled means.
    if (is_primary && d.sweep()) {
      const double thr = opt.crossover_threshold_pct;
      const auto R_ = static_cast<std::size_t>(ctx.m.rows());
      for (std::size_t a = 0; a < na; ++a)
        for (int o : {kJSum, kJMax}) {
          // first channel index (or nch = not reached) of both events for a vector of means per column
          auto first_events = [&](auto&& mean_at) {
            std::pair<int, int> ev{nch, nch};
            Eigen::VectorXd mv(static_cast<Eigen::Index>(nb));
            auto ref_in = [&](int c) {
              for (std::size_t b = 0; b < nb; ++b) mv(static_cast<Eigen::Index>(b)) = mean_at(ctx.col(a, c, o, b));
              return argmin_first(mv, all_b);
            };
            const int b0 = ref_in(kIdeal);
            for (int c = 1; c < nch && (ev.first == nch || ev.second == nch); ++c) {
              const int bc = ref_in(c);
              if (ev.first == nch && bc != b0) ev.first = c;
              const double rr = pct_ratio(mean_at(ctx.col(a, c, o, static_cast<std::size_t>(b0))),
                                          mean_at(ctx.col(a, c, o, static_cast<std::size_t>(bc))));
              if (ev.second == nch && std::isfinite(rr) && rr > thr) ev.second = c;
            }
            return ev;
          };
          const auto full = first_events([&](std::size_t col) { return ctx.mu(static_cast<Eigen::Index>(col)); });
          std::vector<int> boot_first(R_), boot_second(R_);
          for (std::size_t r = 0; r < R_; ++r) {
            const auto ev = first_events(
                [&](std::size_t col) { return ctx.m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(col)); });
            boot_first[r] = ev.first;
            boot_second[r] = ev.second;
          }
          for (int kind = 0; kind < 2; ++kind) {
            CrossoverRow x;
            x.set = s.name;
            x.allocator = d.allocators[a];
            x.objective = o;
            x.kind = kind == 0 ? "reference_moves" : "R_above_threshold";
            if (kind == 1) x.threshold_pct = thr;
            const int c_full = kind == 0 ? full.first : full.second;
            x.channel = c_full < nch ? c_full : -1;
            x.level = c_full < nch ? d.severity[static_cast<std::size_t>(c_full)] : kNaN;
            std::vector<int> v = kind == 0 ? boot_first : boot_second;
            std::vector<std::size_t> count(static_cast<std::size_t>(nch), 0);
            std::size_t reached = 0;
            for (int c : v)
              if (c < nch) {
                ++reached;
                ++count[static_cast<std::size_t>(c)];
              }
            x.level_share.assign(static_cast<std::size_t>(nch), 0.0);
            for (std::size_t c = 0; c < count.size(); ++c)
              x.level_share[c] = static_cast<double>(count[c]) / static_cast<double>(R_);
            x.reached_share = static_cast<double>(reached) / static_cast<double>(R_);
            std::sort(v.begin(), v.end());
            // type-1 quantile (inverse empirical distribution): the smallest value with F >= p
            auto q1 = [&](double p) {
              std::size_t k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(R_)));
              k = k == 0 ? 0 : k - 1;
              const int c = v[std::min(k, R_ - 1)];
              return c < nch ? d.severity[static_cast<std::size_t>(c)] : kNaN;
            };
            x.lo = q1(0.025);
            x.hi = q1(0.975);
            res.crossover.push_back(x);
          }
        }
    }

    // Cross-fitting (primary set only).
    if (!is_primary) continue;
    if (n < static_cast<std::size_t>(opt.folds)) {
      res.warnings.push_back("cross-fitting skipped for scenario set '" + s.name + "': " + std::to_string(n) +
                             " scenarios < " + std::to_string(opt.folds) + " folds");
      continue;
    }
    // As many folds as scenarios is leave-one-out: every repetition has the same split (the folds only
    // come in another order) and the same penalty, so it is computed once and said so.
    const bool leave_one_out = n == static_cast<std::size_t>(opt.folds);
    const int reps = leave_one_out ? 1 : opt.reps;
    if (leave_one_out && opt.reps > 1)
      res.warnings.push_back("cross-fitting of scenario set '" + s.name + "': " + std::to_string(n) +
                             " scenarios in as many folds is leave-one-out, the same split in every repetition: "
                             "computed once (1 repetition, not " +
                             std::to_string(opt.reps) + "), so its interval is that one value; fewer --folds "
                             "give repetitions that differ");
    const std::size_t first_cf = res.crossfit.size();
    auto cf_row = [&](std::size_t a, const std::string& analysis, int o, double full) {
      CrossfitRow r;
      r.set = s.name;
      r.allocator = d.allocators[a];
      r.analysis = analysis;
      r.objective = o;
      r.reps = reps;
      r.folds = opt.folds;
      r.full_sample = full;
      return r;
    };
    // Row layout per allocator: comm (J_sum, l = 1..), comm (J_max, l = 1..), objective,
    // objective_excl_B1 (if nb >= 2).
    const std::size_t n_comm = 2 * nl;
    const std::size_t per_alloc = n_comm + (nb >= 2 ? 2 : 1);
    for (std::size_t a = 0; a < na; ++a) {
      const auto* ct = &res.comm_transfer[res.comm_transfer.size() - n_comm * na + n_comm * a];
      for (std::size_t k = 0; k < n_comm; ++k) {
        res.crossfit.push_back(cf_row(a, "communication", ct[k].objective, ct[k].r.est));
        res.crossfit.back().channel = ct[k].channel;
      }
      const std::size_t per_ot = nb >= 2 ? 2 : 1;
      const auto* ot = &res.objective_transfer[res.objective_transfer.size() - per_ot * na + per_ot * a];
      res.crossfit.push_back(cf_row(a, "objective", -1, ot[0].t.est));
      res.crossfit.back().channel = kIdeal;
      if (nb >= 2) {
        res.crossfit.push_back(cf_row(a, "objective_excl_B1", -1, ot[1].t.est));
        res.crossfit.back().channel = kIdeal;
      }
    }
    const auto K = static_cast<std::size_t>(opt.folds);
    Eigen::MatrixXd fold_sum(static_cast<Eigen::Index>(K), s.y.cols());
    std::vector<std::vector<double>> held(res.crossfit.size() - first_cf);
    for (int rep = 1; rep <= reps; ++rep) {
      const auto folds =
          make_folds(n, opt.folds, derive_seed(opt.seed, "crossfit/" + s.name + "/" + std::to_string(rep)));
      for (std::size_t k = 0; k < K; ++k) {
        fold_sum.row(static_cast<Eigen::Index>(k)).setZero();
        for (std::size_t i : folds[k])
          fold_sum.row(static_cast<Eigen::Index>(k)) += s.y.row(static_cast<Eigen::Index>(i));
      }
      const Eigen::RowVectorXd total = fold_sum.colwise().sum();
      for (auto& h : held) h.clear();
      for (std::size_t k = 0; k < K; ++k) {
        const Eigen::RowVectorXd train = total - fold_sum.row(static_cast<Eigen::Index>(k));
        auto seg = [&](const Eigen::RowVectorXd& v, std::size_t a, int c, int o) -> Eigen::VectorXd {
          return v.segment(static_cast<Eigen::Index>(d.col(a, c, o, 0)), static_cast<Eigen::Index>(nb)).transpose();
        };
        const Eigen::RowVectorXd hk = fold_sum.row(static_cast<Eigen::Index>(k));
        auto hv = [&](std::size_t a, int c, int o, int b) {
          return hk(static_cast<Eigen::Index>(d.col(a, c, o, static_cast<std::size_t>(b))));
        };
        for (std::size_t a = 0; a < na; ++a) {
          const std::size_t base = first_cf + a * per_alloc;
          for (int o : {kJSum, kJMax}) {
            const int bi = argmin_first(seg(train, a, kIdeal, o), all_b);
            for (int l = 1; l < nch; ++l) {
              const int bl = argmin_first(seg(train, a, l, o), all_b);
              const std::size_t k = static_cast<std::size_t>(o) * nl + static_cast<std::size_t>(l - 1);
              auto& row = res.crossfit[base + k];
              ++row.selections[{d.bs[static_cast<std::size_t>(bi)], d.bs[static_cast<std::size_t>(bl)]}];
              held[base - first_cf + k].push_back(pct_ratio(hv(a, l, o, bi), hv(a, l, o, bl)));
            }
          }
          for (std::size_t v = 0; v + n_comm < per_alloc; ++v) {
            const auto& allowed = v == 0 ? all_b : no_b1;
            const int bs_ = argmin_first(seg(train, a, kIdeal, kJSum), allowed);
            const int bm = argmin_first(seg(train, a, kIdeal, kJMax), allowed);
            auto& row = res.crossfit[base + n_comm + v];
            ++row.selections[{d.bs[static_cast<std::size_t>(bs_)], d.bs[static_cast<std::size_t>(bm)]}];
            held[base - first_cf + n_comm + v].push_back(
                pct_ratio(hv(a, kIdeal, kJMax, bs_), hv(a, kIdeal, kJMax, bm)));
          }
        }
      }
      for (std::size_t i = 0; i < held.size(); ++i) {
        double sum = 0.0;
        for (double x : held[i]) sum += x;
        res.crossfit[first_cf + i].rep_penalty.push_back(sum / static_cast<double>(held[i].size()));
      }
    }
    for (std::size_t i = first_cf; i < res.crossfit.size(); ++i) {
      auto& r = res.crossfit[i];
      double sum = 0.0;
      for (double x : r.rep_penalty) sum += x;
      r.mean = sum / static_cast<double>(r.rep_penalty.size());
      std::tie(r.lo, r.hi) = percentiles(r.rep_penalty, 0.025, 0.975);
    }
  }
  res.analysis_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace mrtb::analysis
