// `mrtb campaign CAMPAIGN.yaml` and `mrtb merge SHARD_DIR... --out DIR`.
#include "mrtb/campaign/cli.hpp"

#include <atomic>
#include <cstdio>
#include <iostream>
#include <regex>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/commands.hpp"
#include "mrtb/orchestrator/signals.hpp"

namespace mrtb::campaign {

namespace {

// Seconds to one decimal, as a person reads a duration.
std::string seconds_1(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", s);
  return b;
}


void parse_shard(const std::string& s, int& i, int& n) {
  std::smatch m;
  static const std::regex re("^([0-9]+)/([0-9]+)$");
  if (!std::regex_match(s, m, re)) throw InputError("--shard: must be I/N, e.g. 2/8 (got '" + s + "')");
  i = std::stoi(m[1]);
  n = std::stoi(m[2]);
  if (n < 1 || i < 1 || i > n) throw InputError("--shard: need 1 <= I <= N (got '" + s + "')");
}

struct CampaignOpts {
  std::string file, transport, out, shard, progress = "auto";
  int jobs = 0, retries = -1;
  bool status = false, list = false, keep_work = false, repair = false;
};

// The executor's options from the command line (`retries_given`: --retries was given).
Options options_of(const CampaignOpts& o, bool retries_given) {
  Options opt;
  if (!o.shard.empty()) parse_shard(o.shard, opt.shard_i, opt.shard_n);
  opt.out_dir = o.out;
  opt.transport = o.transport;
  if (o.jobs < 0 || o.jobs > kMaxJobs)
    throw InputError("--jobs: must be in [0, " + std::to_string(kMaxJobs) + "] (0 = number of cores; got " +
                     std::to_string(o.jobs) + ")");
  if (retries_given && (o.retries < 0 || o.retries > kMaxRetries))
    throw InputError("--retries: must be in [0, " + std::to_string(kMaxRetries) + "] (got " +
                     std::to_string(o.retries) + ")");
  opt.jobs = o.jobs;
  opt.retries = o.retries;
  opt.keep_work_dirs = o.keep_work;
  opt.repair_journal = o.repair;
  if (o.progress == "auto")
    opt.progress = ProgressMode::Auto;
  else if (o.progress == "bar")
    opt.progress = ProgressMode::Bar;
  else if (o.progress == "lines")
    opt.progress = ProgressMode::Lines;
  else if (o.progress == "none")
    opt.progress = ProgressMode::None;
  else
    throw InputError("--progress: must be auto, bar, lines or none (got '" + o.progress + "')");
  return opt;
}

// A shard holds whole scenarios, so shards past the campaign's scenario count hold no run: said plainly
// (the shard still finishes, with empty tables, so that a merge of all N shards works). "" otherwise.
std::string empty_shard_note(const Campaign& c, const Options& opt) {
  const size_t scenarios = scenario_count(c);
  if (opt.shard_n <= 1 || size_t(opt.shard_i) <= scenarios) return "";
  return "campaign " + c.name + ": shard " + std::to_string(opt.shard_i) + "/" + std::to_string(opt.shard_n) +
         " holds no runs: a shard holds whole scenarios and the campaign has " + std::to_string(scenarios) +
         " scenario(s), so " +
         (scenarios + 1 == size_t(opt.shard_n)
              ? "shard " + std::to_string(opt.shard_n) + " of " + std::to_string(opt.shard_n) + " is empty"
              : "shards " + std::to_string(scenarios + 1) + "-" + std::to_string(opt.shard_n) + " of " +
                    std::to_string(opt.shard_n) + " are empty") +
         " (use at most " + std::to_string(scenarios) + " shards)";
}

// --status: the progress recorded in the folder's journal.
void print_status(const Campaign& c, const std::string& out) {
  Status s = journal_status(out);
  size_t total = 0;
  for (size_t i = 0; i < s.header.total; ++i) total += s.header.holds(i);
  std::cout << "campaign " << s.header.campaign << " (" << out << ", shard " << s.header.shard_i << "/"
            << s.header.shard_n << "): " << s.finished << "/" << total << " runs recorded, " << s.ok << " ok, "
            << s.failed_attempts << " failed attempts"
            << (s.header.fingerprint != c.fingerprint ? " [WARNING: journal of a different campaign]" : "") << "\n";
  if (!s.damage.empty()) std::cout << "WARNING: " << s.damage << "\n";
}

// Runs the campaign and prints its summary line, the real-time verdicts and the failed runs.
void run_and_report(const Campaign& c, const Options& opt, const std::string& shard, const std::string& out) {
  check_writable(campaign_output_target(c, opt));  // a refusal is the only line printed
  size_t bound_free = 0;  // levels that run once, not at every B
  for (const auto& lv : c.allocator_levels) bound_free += lv.bound_free;
  std::cerr << "campaign " << c.name << ": " << c.size() << " runs in the matrix (" << c.sets.size()
            << " scenario sets x " << c.seeds.size() << " seeds x " << c.allocators.size() << " allocators x "
            << c.bundle_lengths.size() << " B x " << c.channels.size() << " channels"
            << (bound_free ? ", " + std::to_string(bound_free) + " bound-free at B = " + std::to_string(kBoundFreeB) : "")
            << ")"
            << (opt.shard_n > 1 ? ", shard " + shard : std::string()) << " -> " << out << "\n";
  if (const std::string why = empty_shard_note(c, opt); !why.empty()) std::cerr << why << "\n";
  Result r;
  {
    StopSignals guard("mrtb campaign");
    r = run_campaign(c, opt);
  }
  if (r.interrupted) {
    std::cerr << "campaign " << c.name << ": interrupted after " << (r.done_before + r.ran) << "/" << r.total
              << " runs (journal synced); run the same command again to resume\n";
    cli::exit_status() = r.exit_code();
    return;
  }
  std::cout << "campaign " << c.name << ": " << r.total << " runs (" << r.ok << " ok, " << r.failed << " failed; "
            << r.done_before << " from earlier sessions, " << r.ran << " run now in " << seconds_1(r.seconds) << " s) -> "
            << r.out_dir << "\n";
  if (r.realtime.trials > 0) std::cout << r.realtime.line(r.realtime_policy.c_str()) << "\n";
  if (!r.failures.empty()) {
    std::cout << "failed runs:\n";
    for (auto& f : r.failures)
      std::cout << "  " << f.run_id << ": " << f.status << " after " << f.attempts << " attempt(s)"
                << (f.error.empty() ? "" : ": " + f.error) << "\n";
  }
  cli::exit_status() = r.exit_code();
}

void add_campaign_command(CLI::App& app) {
  auto o = std::make_shared<CampaignOpts>();
  auto* sub = app.add_subcommand("campaign", "Run (or resume) a campaign: every run of its factor matrix, K at a time");
  sub->add_option("campaign", o->file, "Campaign YAML file")->required();
  sub->add_option("--jobs,-j", o->jobs,
                  "Runs at a time, at most 128 (default: the file's jobs:, else the number of cores)");
  sub->add_option("--transport", o->transport, "dds or inproc (default: the file's transport:, else dds)");
  sub->add_option("--shard", o->shard, "Run only shard I of N (whole scenarios: those whose ordinal mod N == I-1), e.g. 2/8");
  sub->add_option("--out", o->out, "Output folder (default: output.dir, plus shard-I-of-N when sharded)");
  sub->add_option("--retries", o->retries, "Retries of a failed run, 0-100 (default: the file's retries:, else 2)");
  sub->add_option("--progress", o->progress, "auto | bar | lines | none (auto: a bar on a terminal, lines otherwise)");
  sub->add_flag("--status", o->status, "Print the progress recorded in the output folder's journal and exit");
  sub->add_flag("--list", o->list, "Print the run matrix (index and run id) and exit");
  sub->add_flag("--keep-work", o->keep_work, "Keep the per-run work folders (DDS process logs) of successful runs");
  sub->add_flag("--repair", o->repair,
                "Go on with a damaged journal: keep every record that verifies, drop the damaged bytes (their "
                "runs are run again; the original is kept as journal.mrtbj.damaged)");
  sub->callback([o, sub] {
    if (sub->count("--out") && o->out.empty())
      throw InputError("--out: campaign output folder '': the path is empty (give a folder)");
    Campaign c = load_campaign(o->file);
    const Options opt = options_of(*o, sub->count("--retries") > 0);
    if (o->list) {
      for (auto& r : c.runs)
        if (in_shard(c, r.index, opt.shard_i, opt.shard_n)) std::cout << r.index << " " << r.id << "\n";
      if (const std::string why = empty_shard_note(c, opt); !why.empty()) std::cerr << why << "\n";
      return;
    }
    const std::string out = output_dir_for(c, opt);
    if (o->status) {
      print_status(c, out);
      return;
    }
    run_and_report(c, opt, o->shard, out);
  });
}

void add_merge_command(CLI::App& app) {
  struct MergeOpts {
    std::vector<std::string> dirs;
    std::string out;
    bool partial = false;
  };
  auto mo = std::make_shared<MergeOpts>();
  auto* merge = app.add_subcommand("merge", "Combine the output folders of a campaign's shards into one set of tables");
  merge->add_option("shards", mo->dirs, "Shard output folders (or earlier merged folders)")->required();
  merge->add_option("--out", mo->out, "Output folder for the combined tables")->required();
  merge->add_flag("--partial", mo->partial,
                  "Allow runs to be missing: merge some shards now, merge the result with the rest later "
                  "(or resume it with `mrtb campaign ... --out`)");
  merge->callback([mo] {
    if (mo->out.empty()) throw InputError("merge: --out: merge output folder '': the path is empty (give a folder)");
    std::string summary;
    merge_shards(mo->dirs, mo->out, &summary, mo->partial);
    std::cout << summary << "\n";
  });
}

}  // namespace

void add_campaign_commands(CLI::App& app) {
  add_campaign_command(app);
  add_merge_command(app);
}

}  // namespace mrtb::campaign
