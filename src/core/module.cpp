#include "core/module.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "opencv_extras/opencv_extras_api.hpp"
#include "segcat/core.hpp"

namespace segcat::detail {

void* openModule(const char* env, const std::vector<std::string>& candidates,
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
  return handle;
}

void* moduleSymbol(void* module, const char* name, const std::string& what) {
  void* symbol = dlsym(module, name);
  if (!symbol) throw Error(what, std::string("module lacks ") + name);
  return symbol;
}

const opencv_extras::Api& opencvExtras() {
  static std::mutex mutex;
  static const opencv_extras::Api* api = nullptr;
  std::lock_guard lock(mutex);
  if (api) return *api;
  const std::string what = "OpenCV extras module";
  void* module =
      openModule("SEGCAT_OPENCV_EXTRAS",
                 {SEGCAT_OPENCV_EXTRAS_BUILD_PATH, SEGCAT_OPENCV_EXTRAS_INSTALL_PATH}, what);
  const auto get = reinterpret_cast<decltype(&segcat_opencv_extras_api)>(
      moduleSymbol(module, "segcat_opencv_extras_api", what));
  const opencv_extras::Api* loaded = get();
  if (!loaded || loaded->abi_version != opencv_extras::kAbiVersion) {
    throw Error(what, "module of another segcat build (interface " +
                          std::to_string(loaded ? loaded->abi_version : 0) + ", expected " +
                          std::to_string(opencv_extras::kAbiVersion) + ")");
  }
  api = loaded;
  return *api;
}

}  // namespace segcat::detail
