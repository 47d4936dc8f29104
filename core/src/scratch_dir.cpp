#include "mrtb/core/scratch_dir.hpp"

#include <stdlib.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "mrtb/core/errors.hpp"

namespace mrtb {

ScratchDir::ScratchDir(const std::string& prefix, const std::string& what) {
  const char* t = std::getenv("TMPDIR");
  std::string tmpl = std::string(t && *t ? t : "/tmp") + "/" + prefix + "-XXXXXX";
  if (!::mkdtemp(tmpl.data()))
    throw InputError(what + ": cannot make a scratch folder " + tmpl + " (" + std::strerror(errno) + ")");
  dir_ = tmpl;
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

}  // namespace mrtb
