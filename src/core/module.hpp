// Loadable modules (dlopen): the libraries segcat uses only for some runs (PCL's segmentation, the
// OpenCV modules for other image formats, video, windows and the ximgproc peer) live in modules
// that a process maps when it first needs them, so that every other run does not pay their
// dynamic linking at start-up (docs/architecture.md, "Dependencies").
#pragma once

#include <string>
#include <vector>

namespace segcat::opencv_extras {
struct Api;
}

namespace segcat::detail {

// The module file for `what` (a human-readable name for errors): the path in the environment
// variable `env` when that is set, else the first of `candidates` that exists (the build tree's,
// then the installed one), opened with RTLD_NOW | RTLD_LOCAL and never closed. Throws
// segcat::Error naming the file and the reason when it is missing or cannot be loaded.
void* openModule(const char* env, const std::vector<std::string>& candidates,
                 const std::string& what);

// The address of `name` in a module from openModule; throws segcat::Error when it is missing.
void* moduleSymbol(void* module, const char* name, const std::string& what);

// The OpenCV extras module (src/opencv_extras), loaded on the first call (thread-safe; a failure
// is retried by the next call): SEGCAT_OPENCV_EXTRAS when set, else the build tree's, else the
// installed one. Throws segcat::Error when it is missing or of another build.
const opencv_extras::Api& opencvExtras();

}  // namespace segcat::detail
