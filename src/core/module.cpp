#include "core/module.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

#include "opencv_extras/opencv_extras_api.hpp"
#include "segcat/core.hpp"

namespace segcat::detail {

Module openModule(const char* env, const std::vector<std::string>& candidates,
                  const std::string& what) {
  std::vector<std::string> paths = candidates;
  if (const char* from_env = std::getenv(env); from_env && *from_env) paths = {from_env};
  std::string path;
  for (const std::string& candidate : paths) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) {
      path = candidate;
      break;
    }
  }
  if (path.empty()) {
    throw Error(paths.empty() ? std::string() : paths.front(),
                what + " not found (set " + env + " to its path)");
  }
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) throw Error(path, "cannot load the " + what + ": " + dlerror());
  return {handle, path};
}

void* moduleSymbol(const Module& module, const char* name, const std::string& what) {
  void* symbol = dlsym(module.handle, name);
  if (!symbol) throw Error(module.path, what + " lacks " + name);
  return symbol;
}

const opencv_extras::Api& opencvExtras() {
  return loadModuleApi<opencv_extras::Api>(
      "SEGCAT_OPENCV_EXTRAS", {SEGCAT_OPENCV_EXTRAS_BUILD_PATH, SEGCAT_OPENCV_EXTRAS_INSTALL_PATH},
      "segcat_opencv_extras_api", "OpenCV extras module");
}

}  // namespace segcat::detail
