// Loadable modules (dlopen): the libraries segcat uses only for some runs (PCL's PCD reader and
// segmentation, the OpenCV modules for other image formats, video, windows and the ximgproc peer)
// live in modules that a process maps when it first needs them, so that every other run does not
// pay their dynamic linking at start-up (docs/architecture.md, "Dependencies").
#pragma once

#include <mutex>
#include <string>
#include <vector>

#include "segcat/core.hpp"

namespace segcat::opencv_extras {
struct Api;
}

namespace segcat::detail {

// An opened module: its dlopen handle and the file it came from (errors name it).
struct Module {
  void* handle = nullptr;
  std::string path;
};

// The module file for `what` (a human-readable name for errors): the path in the environment
// variable `env` when that is set, else the first of `candidates` that exists (the build tree's,
// then the installed one), opened with RTLD_NOW | RTLD_LOCAL and never closed. Throws
// segcat::Error naming the file and the reason when it is missing or cannot be loaded.
Module openModule(const char* env, const std::vector<std::string>& candidates,
                  const std::string& what);

// The address of `name` in `module`; throws segcat::Error naming the module's file when it is
// missing.
void* moduleSymbol(const Module& module, const char* name, const std::string& what);

// A module's table of functions `Api` (a struct whose first member, abi_version, defaults to the
// interface version this build expects), loaded on the first call (thread-safe; a failure is
// retried by the next call). Throws segcat::Error when the module is missing or of another build.
template <class Api>
const Api& loadModuleApi(const char* env, const std::vector<std::string>& candidates,
                         const char* symbol, const std::string& what) {
  static std::mutex mutex;
  static const Api* api = nullptr;
  std::lock_guard lock(mutex);
  if (api) return *api;
  // The entry point returns the table: a function of no arguments, called through its own type.
  const Module module = openModule(env, candidates, what);
  const auto entry = reinterpret_cast<const Api* (*)()>(moduleSymbol(module, symbol, what));
  const Api* table = entry();
  const int expected = Api{}.abi_version;
  if (!table || table->abi_version != expected) {
    throw Error(module.path, what + " of another segcat build (interface " +
                                 std::to_string(table ? table->abi_version : 0) + ", expected " +
                                 std::to_string(expected) + ")");
  }
  api = table;
  return *api;
}

// The OpenCV extras module (src/opencv_extras), loaded on the first call (thread-safe; a failure
// is retried by the next call): SEGCAT_OPENCV_EXTRAS when set, else the build tree's, else the
// installed one. Throws segcat::Error when it is missing or of another build.
const opencv_extras::Api& opencvExtras();

}  // namespace segcat::detail
