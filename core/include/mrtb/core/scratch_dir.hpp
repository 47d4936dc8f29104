#pragma once
// A private scratch folder: a new 0700 directory made by mkdtemp under $TMPDIR (else /tmp), so never
// one another user planted; removed with everything in it when the object goes.
#include <string>

namespace mrtb {

class ScratchDir {
 public:
  // `prefix` names the folder (PREFIX-XXXXXX); `what` starts the InputError when none can be made.
  ScratchDir(const std::string& prefix, const std::string& what);
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return dir_; }

 private:
  std::string dir_;
};

}  // namespace mrtb
