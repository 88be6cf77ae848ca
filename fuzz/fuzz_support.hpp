// Shared by the fuzz targets: a scratch folder per process for parsers that take paths, and the
// rule that segcat::Error is the only acceptable failure (anything else escapes to libFuzzer).
#pragma once

#include "segcat/core.hpp"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace segcat::fuzz {

namespace fs = std::filesystem;

// One folder per process (libFuzzer's -fork/-jobs children each get their own), removed at exit:
// every input reuses the same files, so nothing accumulates however long a run is.
inline const fs::path& scratchDir() {
  static const fs::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    fs::path d = fs::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
                 ("segcat-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(scratchDir(), ec);
    });
    return d;
  }();
  return dir;
}

// Replaces scratchDir()/name (folders created as needed) with `bytes`.
inline fs::path writeScratch(const std::string& name, std::string_view bytes) {
  const fs::path path = scratchDir() / name;
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

inline void removeScratch(const std::string& name) {
  std::error_code ec;
  fs::remove(scratchDir() / name, ec);
}

// The input cut at NUL bytes into at most `parts` pieces (the last one keeps any further NULs):
// a target that needs several files or strings takes them from one input this way.
inline std::vector<std::string_view> splitInput(const std::uint8_t* data, std::size_t size,
                                                std::size_t parts) {
  std::vector<std::string_view> out;
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  while (out.size() + 1 < parts) {
    const std::size_t nul = rest.find('\0');
    if (nul == std::string_view::npos) break;
    out.push_back(rest.substr(0, nul));
    rest.remove_prefix(nul + 1);
  }
  out.push_back(rest);
  return out;
}

// Runs `parse`; a segcat::Error is the expected end of a bad input. Any other exception is not
// caught, so it reaches std::terminate and libFuzzer reports it as a crash with the input.
template <class F>
void expectOnlySegcatErrors(F&& parse) {
  try {
    parse();
  } catch (const segcat::Error&) {
  }
}

}  // namespace segcat::fuzz
