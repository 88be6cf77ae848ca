#include "segcat/core.hpp"

#include <iostream>

namespace segcat {

Intrinsics Intrinsics::scaled(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  // Pixel centres: a principal point at (w-1)/2 stays in the centre.
  return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, new_width, new_height};
}

Error::Error(std::string file, std::string reason)
    : std::runtime_error(file.empty() ? reason : file + ": " + reason),
      file_(std::move(file)),
      reason_(std::move(reason)) {}

void warn(const std::string& message) {
  std::cerr << "segcat: warning: " << message << '\n';
}

}  // namespace segcat
