#pragma once
// "May I write here": the one rule every mrtb command that writes output follows (docs/configuration.md
// "Output folders"), the marker by which mrtb knows a folder it wrote, and the writers that keep to it.
//
// A target is refused, with a one-line InputError naming the path and the reason, when:
//   - the path is empty, a symbolic link (dangling or not), or under something that is not a folder;
//   - it is one of the command's inputs or a folder holding one (e.g. `analyze runs/camp --out runs`);
//   - it belongs to another user;
//   - a folder target is a file, or a non-empty folder that is not an earlier folder of the same kind
//     (the kind's `earlier` check decides; `force` is handed to it and never overrides anything else);
//   - a file target is a folder or not a regular file, or exists and `force` is not given.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace mrtb {

struct OutputTarget {
  std::string option;  // how the user named the path ("--out", "c.yaml: key 'output.dir'"); starts the message
  std::string what;    // what is written there ("output folder", "analysis folder", "picture", ...)
  std::string path;    // as given
  bool folder = true;  // a folder (written whole or into) or a file (replaced whole)
  bool force = false;  // --force
  std::vector<std::string> inputs;  // what the command reads: never the target, nor inside it
  // Folder targets: whether a folder that is not empty is an earlier folder of this kind that may be
  // used ("" if so, else why not). Without it, only an absent or empty folder is used.
  std::function<std::string(const std::filesystem::path& folder, bool force)> earlier;
};

// A file target: `option` and `what` name it in messages.
OutputTarget file_target(std::string option, std::string what, std::string path, bool force,
                         std::vector<std::string> inputs = {});

// The target as an absolute, lexically normal path without a trailing '/'.
std::filesystem::path target_path(const std::string& path);
// "" when the command may write at t.path, else why not.
std::string why_not_writable(const OutputTarget& t);
// Throws InputError("OPTION: WHAT /abs/path: why") unless the command may write at t.path.
void check_writable(const OutputTarget& t);

// Writes `text` to a new file at `path` (O_CREAT | O_EXCL | O_NOFOLLOW: never an existing file, never
// through a link), synced when `durable`; throws std::runtime_error and leaves no file if that fails.
void write_new_file(const std::filesystem::path& path, const std::string& text, bool durable);
// fsync of a folder (a rename in it is durable after this).
void sync_folder(const std::filesystem::path& dir);

// Writes `text` to the file target `t` (t.folder false): checks it, creates missing parent folders,
// writes a temporary file beside it (created O_EXCL | O_NOFOLLOW), syncs it and renames it into place.
// Without t.force the rename never replaces a file that appeared meanwhile.
void write_output_file(const OutputTarget& t, const std::string& text);
// Moves the file `from` (a file of ours on the target's file system) to the file target `t` (checked
// before by the caller): replaces a file there only with t.force.
void place_output_file(const OutputTarget& t, const std::filesystem::path& from);

// The hidden file by which mrtb knows a folder it wrote whole (run and analysis folders):
//   mrtb-folder 1 kind=<kind> id=<32 hex digits>
//   then the name of every entry mrtb wrote at the folder's top level, one a line.
inline constexpr const char* kFolderMarkerFile = ".mrtb-folder";
struct FolderMarker {
  std::string kind, id;
  std::vector<std::string> entries;
};
// 128 random bits as 32 hex digits.
std::string new_folder_id();
// The marker of `folder`, or nothing unless it is a regular file (not a link) in the marker's format.
std::optional<FolderMarker> read_folder_marker(const std::filesystem::path& folder);
// An `earlier` check for folders written whole: the folder's marker names `kind` and `confirm(folder,
// id)` holds (e.g. the folder's run.yaml records the same id); an entry the marker does not list (a
// user's file) is refused unless `force`. `name` is the kind in messages ("run folder").
std::string earlier_marked_folder(const std::filesystem::path& folder, bool force, const std::string& kind,
                                  const std::string& name,
                                  const std::function<bool(const std::filesystem::path&, const std::string&)>& confirm);

// Makes the folders of `rel` (e.g. "plots/t10/hipc") inside `base`, a folder of ours, one component
// at a time (mkdir); throws std::runtime_error when something other than a real folder of this user (a
// link, a file) is in the way.
void make_real_folders(const std::filesystem::path& base, const std::filesystem::path& rel);

// A new private folder beside `target` (.NAME.tmp-PID, made with mkdir: never an existing path) for
// what is written before it is moved into place. Staging folders of this user's killed writes of the
// same target (their pid is gone) are removed first.
std::filesystem::path make_staging_folder(const std::filesystem::path& target, unsigned mode);

// The refusal of a folder without a marker that looks like one an older mrtb wrote (`name` with its
// article, "a run folder"; `evidence` says what it holds, "a run.yaml"): it cannot be told from a
// user's folder, so the user removes it.
std::string older_mrtb_folder(const std::string& name, const std::string& evidence);

// A folder written whole: everything goes to a staging folder beside the target (.NAME.tmp-PID), which
// commit() renames into place, so a crash or Ctrl-C never leaves a half-written folder and a refused
// target is never touched.
class StagedFolder {
 public:
  // Checks `target` (a folder target) and creates the staging folder; `kind` goes into the marker.
  StagedFolder(OutputTarget target, std::string kind);
  ~StagedFolder();  // removes the staging folder unless committed
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  const std::string& path() const { return final_; }
  const std::string& staging() const { return tmp_; }
  const std::string& id() const { return id_; }
  // Writes the marker (listing every entry in the staging folder), checks the target again and renames
  // the staging folder into place (an earlier folder there goes). If the target may no longer be used,
  // the results stay in TARGET.new-PID and an InputError says so.
  void commit();

 private:
  OutputTarget target_;
  std::string kind_, id_, final_, tmp_;
  bool committed_ = false;
};

}  // namespace mrtb
