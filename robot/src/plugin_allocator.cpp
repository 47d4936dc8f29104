#include "mrtb/robot/plugin_allocator.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/core/pyrandom.hpp"
#include "mrtb/core/sha256.hpp"

namespace mrtb {

namespace fs = std::filesystem;

namespace {

fs::path program_dir() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

}  // namespace

std::string find_allocator_plugin(const std::string& spec, const std::string& base_dir,
                                  const std::vector<std::string>& search_dirs) {
  if (spec.empty()) throw PluginError("no plugin file given");
  fs::path sp(spec);
  if (sp.is_absolute() || spec.find('/') != std::string::npos) {
    fs::path p = sp.is_absolute() ? sp : fs::path(base_dir) / sp;
    p = fs::absolute(p).lexically_normal();
    if (!is_file(p)) throw PluginError(p.string() + ": no such file");
    return p.string();
  }
  std::vector<fs::path> dirs;
  for (auto& d : search_dirs) dirs.push_back(d);
  if (const char* env = std::getenv("MRTB_PLUGIN_PATH")) {
    std::string s = env;
    size_t a = 0;
    while (a <= s.size()) {
      size_t b = s.find(':', a);
      if (b == std::string::npos) b = s.size();
      if (b > a) dirs.push_back(s.substr(a, b - a));
      a = b + 1;
    }
  }
  if (auto pd = program_dir(); !pd.empty()) dirs.push_back((pd / ".." / "lib" / "mrtb" / "plugins").lexically_normal());
  std::vector<std::string> names{spec};
  if (sp.extension() != ".so") names.push_back("lib" + spec + ".so");
  std::string searched;
  for (auto& d : dirs)
    for (auto& n : names) {
      fs::path p = fs::absolute(d / n).lexically_normal();
      if (is_file(p)) return p.string();
      searched += (searched.empty() ? "" : ", ") + p.string();
    }
  throw PluginError(spec + ": not found (searched: " + (searched.empty() ? "nothing" : searched) + ")");
}

namespace {

// The cache's lock, held across fork() so that a child forked while another thread loads a plugin
// (a campaign's worker processes) finds it free.
std::mutex& plugin_cache_mutex() {
  static std::mutex mu;
  static const int registered = ::pthread_atfork([] { plugin_cache_mutex().lock(); },
                                                 [] { plugin_cache_mutex().unlock(); },
                                                 [] { plugin_cache_mutex().unlock(); });
  (void)registered;
  return mu;
}

bool same_file(const struct stat& a, const struct stat& b) {
  return a.st_dev == b.st_dev && a.st_ino == b.st_ino && a.st_size == b.st_size &&
         a.st_mtim.tv_sec == b.st_mtim.tv_sec && a.st_mtim.tv_nsec == b.st_mtim.tv_nsec;
}

}  // namespace

const LoadedPlugin& load_allocator_plugin(const std::string& path) {
  static std::map<std::string, std::unique_ptr<LoadedPlugin>> cache;
  std::mutex& mu = plugin_cache_mutex();
  std::lock_guard<std::mutex> lock(mu);
  if (auto it = cache.find(path); it != cache.end()) return *it->second;
  if (!is_file(path)) throw PluginError(path + ": no such file");
  // The content hash of what is loaded: the file is read through a descriptor, then dlopen()ed by its
  // path; the path must still name the file that was hashed (device, inode, size, modification time),
  // else it was replaced in between (a rebuild) and is refused rather than recorded wrongly.
  std::string sha;
  struct stat hashed {};
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw PluginError(path + ": cannot be read: " + std::strerror(errno));
    const bool ok = ::fstat(fd, &hashed) == 0 && sha256_fd(fd, sha);
    const int e = errno;
    ::close(fd);
    if (!ok) throw PluginError(path + ": cannot be read: " + std::strerror(e));
  }
  // RTLD_LOCAL: two plugins never see each other's symbols. Never dlclose'd: instances may outlive
  // the caller's interest, and unloading buys nothing in a run.
  void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    const char* e = ::dlerror();
    throw PluginError(path + ": cannot be loaded: " + (e ? e : "dlopen failed"));
  }
  if (struct stat now {}; ::stat(path.c_str(), &now) != 0 || !same_file(now, hashed)) {
    ::dlclose(h);
    throw PluginError(path + ": the file changed while it was being loaded (rebuilt?); try again");
  }
  ::dlerror();
  void* sym = ::dlsym(h, MRTB_ALLOCATOR_ENTRY_SYMBOL);
  if (!sym) {
    ::dlclose(h);
    throw PluginError(path + ": no symbol " MRTB_ALLOCATOR_ENTRY_SYMBOL " (not an mrtb allocator plugin)");
  }
  auto entry = reinterpret_cast<mrtb_allocator_plugin_entry_fn>(sym);
  const mrtb_allocator_plugin* api;
  {
    AllocatorCallScope mark(MRTB_ALLOCATOR_ENTRY_SYMBOL, nullptr);
    api = entry();
  }
  auto fail = [&](const std::string& why) -> const LoadedPlugin& {
    ::dlclose(h);
    throw PluginError(path + ": " + why);
  };
  if (!api) return fail(MRTB_ALLOCATOR_ENTRY_SYMBOL "() returned no descriptor");
  if (api->abi_version != MRTB_ALLOCATOR_ABI_VERSION)
    return fail("plugin ABI version " + std::to_string(api->abi_version) + ", this mrtb needs " +
                std::to_string(MRTB_ALLOCATOR_ABI_VERSION) + " (rebuild the plugin against this mrtb's headers)");
  if (api->struct_size < sizeof(mrtb_allocator_plugin))
    return fail("descriptor of " + std::to_string(api->struct_size) + " bytes, expected " +
                std::to_string(sizeof(mrtb_allocator_plugin)));
  if (!api->name || !*api->name) return fail("descriptor has no name");
  if (!api->resolve_params || !api->create || !api->destroy || !api->choose_goal || !api->outbound || !api->receive ||
      !api->recover_stalled)
    return fail("descriptor lacks a function");
  auto lp = std::make_unique<LoadedPlugin>();
  lp->path = path;
  lp->api = api;
  lp->name = api->name;
  lp->version = api->version ? api->version : "";
  lp->sha256 = sha;
  return *cache.emplace(path, std::move(lp)).first->second;
}

namespace {
struct ParamArray {
  explicit ParamArray(const std::map<std::string, std::string>& m) {
    for (auto& [k, v] : m) v_.push_back(mrtb_param{k.c_str(), v.c_str()});
  }
  const mrtb_param* data() const { return v_.empty() ? nullptr : v_.data(); }
  uint32_t size() const { return uint32_t(v_.size()); }
  std::vector<mrtb_param> v_;
};

std::string one_line(const char* s) {
  std::string r = s && *s ? s : "no reason given";
  for (auto& ch : r)
    if (ch == '\n' || ch == '\r') ch = ' ';
  return r;
}
}  // namespace

std::map<std::string, std::string> resolve_plugin_params(const LoadedPlugin& p,
                                                         const std::map<std::string, std::string>& given) {
  ParamArray in(given);
  std::map<std::string, std::string> out;
  char err[MRTB_PLUGIN_ERR_CAP] = "";
  auto sink = [](void* ctx, const char* k, const char* v) {
    if (k) (*static_cast<std::map<std::string, std::string>*>(ctx))[k] = v ? v : "";
  };
  int rc;
  {
    AllocatorCallScope mark("resolve_params", p.name.c_str());
    rc = p.api->resolve_params(in.data(), in.size(), sink, &out, err, sizeof err);
  }
  if (rc != 0)
    throw PluginError(p.name + " (" + p.path + ") rejected its params: " + one_line(err));
  return out;
}

std::string plugin_algorithm_name(const LoadedPlugin& p, const std::map<std::string, std::string>& params) {
  const auto m = params.find("python.module"), c = params.find("python.class");
  if (p.name != "PYTHON" || m == params.end() || c == params.end()) return p.name;
  return m->second + "." + c->second;
}

uint64_t plugin_stream_seed(uint64_t trial_seed, int rid) { return 1000ULL * trial_seed + 100ULL + uint64_t(rid); }

namespace {

// One robot's plugin instance behind the Allocator interface. The view is rebuilt before every call
// (the plugin never holds host memory between calls).
class PluginAllocator final : public Allocator {
 public:
  // The plugin's instance is created at the first call (inside a step), so that a refusal fails the
  // trial with the plugin's reason in both runners (an agent reports errors of a step to the world).
  PluginAllocator(const LoadedPlugin& p, const AllocatorConfig& cfg)
      : p_(p),
        algorithm_(plugin_algorithm_name(p, cfg.params)),
        params_(cfg.params),
        bundle_length_(cfg.bundle_length),
        trial_seed_(cfg.trial_seed) {
    host_.ctx = this;
    host_.publish = [](void* c, uint32_t cat, const uint8_t* d, uint32_t n) {
      return static_cast<PluginAllocator*>(c)->on_publish(cat, d, n);
    };
    host_.random = [](void* c) { return static_cast<PluginAllocator*>(c)->on_random(); };
    host_.clear_current_goal = [](void* c) { static_cast<PluginAllocator*>(c)->on_clear_goal(); };
  }
  ~PluginAllocator() override {
    if (!self_) return;
    AllocatorCallScope mark("destroy", p_.name.c_str());
    p_.api->destroy(self_);
  }
  PluginAllocator(const PluginAllocator&) = delete;
  PluginAllocator& operator=(const PluginAllocator&) = delete;

  std::string name() const override { return algorithm_; }

  std::optional<Cell> choose_goal(RobotState& robot) override {
    Call c(*this, robot, Phase::Choose);
    mrtb_cell g{0, 0};
    int rc;
    {
      AllocatorCallScope mark("choose_goal", p_.name.c_str());
      rc = p_.api->choose_goal(self_, &view_, &host_, &g, err_, sizeof err_);
    }
    if (rc < 0) fail("choose_goal");
    if (rc == 0) return std::nullopt;
    Cell goal{g.x, g.y};
    if (!robot.is_active(goal))
      throw std::runtime_error(where("choose_goal") + "chose " + to_string(goal) + ", which is not an active task");
    return goal;
  }

  void outbound(RobotState& robot, std::vector<Payload>& out) override {
    Call c(*this, robot, Phase::Outbound);
    out_ = &out;
    int rc;
    {
      AllocatorCallScope mark("outbound", p_.name.c_str());
      rc = p_.api->outbound(self_, &view_, &host_, err_, sizeof err_);
    }
    out_ = nullptr;
    if (rc < 0) fail("outbound");
  }

  void receive(RobotState& robot, int sender, const Payload& payload) override {
    auto* m = std::get_if<PluginMsg>(&payload);
    if (!m) return;  // a built-in allocator's message: not ours
    Call c(*this, robot, Phase::Receive);
    int rc;
    {
      AllocatorCallScope mark("receive", p_.name.c_str());
      rc = p_.api->receive(self_, &view_, &host_, sender, m->channel_category, m->data.data(),
                           uint32_t(m->data.size()), err_, sizeof err_);
    }
    if (rc < 0) fail("receive");
  }

  bool recover_stalled(RobotState& robot) override {
    Call c(*this, robot, Phase::Recover);
    int rc;
    {
      AllocatorCallScope mark("recover_stalled", p_.name.c_str());
      rc = p_.api->recover_stalled(self_, &view_, &host_, err_, sizeof err_);
    }
    if (rc < 0) fail("recover_stalled");
    return rc == 1;
  }

 private:
  enum class Phase { None, Choose, Outbound, Receive, Recover };

  // Fills the view for one call and clears the call state afterwards.
  struct Call {
    Call(PluginAllocator& a, RobotState& r, Phase ph) : a_(a) { a_.begin(r, ph); }
    ~Call() {
      a_.phase_ = Phase::None;
      a_.robot_ = nullptr;
    }
    PluginAllocator& a_;
  };

  void begin(RobotState& r, Phase ph) {
    if (!self_) {
      ParamArray a(params_);
      char err[MRTB_PLUGIN_ERR_CAP] = "";
      {
        AllocatorCallScope mark("create", p_.name.c_str());
        self_ = p_.api->create(a.data(), a.size(), bundle_length_, err, sizeof err);
      }
      if (!self_) throw std::runtime_error("allocator plugin " + p_.name + ": create failed: " + one_line(err));
    }
    phase_ = ph;
    robot_ = &r;
    err_[0] = '\0';
    const int side = r.grid.side, cells = side * side;
    active_.assign(size_t(cells), 0);
    valid_.assign(size_t(cells), 0);
    searched_.assign(size_t(cells), 0);
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) {
        const Cell c{x, y};
        const size_t i = size_t(y * side + x);
        active_[i] = r.is_active(c);
        valid_[i] = r.valid_task(c);
        searched_[i] = r.searched.contains(c);
      }
    const PeerMap& pm = r.peers();
    peers_.assign(size_t(r.robot_count), mrtb_cell{0, 0});
    known_.assign(size_t(r.robot_count), 0);
    for (size_t i = 0; i < pm.size() && i < peers_.size(); ++i)
      if (pm[i] && int(i) != r.rid) {
        peers_[i] = mrtb_cell{pm[i]->x, pm[i]->y};
        known_[i] = 1;
      }
    targets_.clear();
    for (Cell t : r.targets) targets_.push_back(mrtb_cell{t.x, t.y});
    view_ = mrtb_robot_view{};
    view_.rid = r.rid;
    view_.robot_count = r.robot_count;
    view_.grid_side = side;
    view_.pos = mrtb_cell{r.pos.x, r.pos.y};
    view_.heading = mrtb_cell{r.heading.x, r.heading.y};
    view_.now = r.now;
    view_.active = active_.data();
    view_.valid = valid_.data();
    view_.searched = searched_.data();
    view_.peers = peers_.data();
    view_.peer_known = known_.data();
    view_.targets = targets_.data();
    view_.target_count = int32_t(targets_.size());
    view_.has_current_goal = r.current_goal.has_value();
    if (r.current_goal) view_.current_goal = mrtb_cell{r.current_goal->x, r.current_goal->y};
    view_.has_last_goal = r.last_goal.has_value();
    if (r.last_goal) view_.last_goal = mrtb_cell{r.last_goal->x, r.last_goal->y};
    view_.collision_avoidance_active = r.collision_avoidance_active;
    if (!stream_) stream_ = std::make_unique<PyRandom>(plugin_stream_seed(trial_seed_, r.rid));
  }

  int on_publish(uint32_t cat, const uint8_t* d, uint32_t n) {
    if (phase_ != Phase::Outbound || !out_ || cat >= uint32_t(kChannelCategoryCount) || n > kPluginMsgMaxBytes ||
        (n > 0 && !d))
      return -1;
    PluginMsg m;
    m.channel_category = uint8_t(cat);
    m.data.assign(d, d + n);
    out_->push_back(std::move(m));
    return 0;
  }
  double on_random() { return stream_ ? stream_->random() : 0.0; }
  void on_clear_goal() {
    if (phase_ == Phase::Receive && robot_) robot_->current_goal.reset();
  }

  std::string where(const char* call) const { return "allocator plugin " + p_.name + ": " + call + ": "; }
  [[noreturn]] void fail(const char* call) { throw std::runtime_error(where(call) + one_line(err_)); }

  const LoadedPlugin& p_;
  std::string algorithm_;
  std::map<std::string, std::string> params_;
  int bundle_length_;
  uint64_t trial_seed_;
  void* self_ = nullptr;
  mrtb_host host_{};
  mrtb_robot_view view_{};
  Phase phase_ = Phase::None;
  RobotState* robot_ = nullptr;
  std::vector<Payload>* out_ = nullptr;
  std::vector<uint8_t> active_, valid_, searched_, known_;
  std::vector<mrtb_cell> peers_, targets_;
  std::unique_ptr<PyRandom> stream_;
  char err_[MRTB_PLUGIN_ERR_CAP] = "";
};

}  // namespace

std::unique_ptr<Allocator> make_plugin_allocator(const AllocatorConfig& cfg) {
  if (cfg.plugin.empty()) throw PluginError("allocator.name is plugin but allocator.plugin is not set");
  const LoadedPlugin& p = load_allocator_plugin(cfg.plugin);
  return std::make_unique<PluginAllocator>(p, cfg);
}

}  // namespace mrtb
