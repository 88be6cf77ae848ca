// Camera intrinsics: the one intrinsics-file parser and the order in which sources pick them.
#include "io/detail.hpp"

#include "core/json_number.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>

namespace segcat::io {

Intrinsics IntrinsicsSpec::forImage(int image_width, int image_height) const {
  Intrinsics k{fx, fy, cx, cy, image_width, image_height};
  if (width > 0 && height > 0 && (width != image_width || height != image_height)) {
    k.width = width;
    k.height = height;
    k = k.scaled(image_width, image_height);
  }
  return k;
}

IntrinsicsSpec primeSenseDefault() {
  IntrinsicsSpec k;  // the in-class defaults are PrimeSense's
  k.width = 640;
  k.height = 480;
  k.origin = "PrimeSense default";
  return k;
}

IntrinsicsSpec checkedIntrinsics(IntrinsicsSpec k, const std::string& origin) {
  if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) || !std::isfinite(k.fy) ||
      !std::isfinite(k.cx) || !std::isfinite(k.cy)) {
    throw Error(origin, "focal lengths must be positive and finite");
  }
  if (k.fx > kMaxIntrinsicsValue || k.fy > kMaxIntrinsicsValue ||
      std::abs(k.cx) > kMaxIntrinsicsValue || std::abs(k.cy) > kMaxIntrinsicsValue) {
    throw Error(origin, "focal lengths and principal point must be at most " +
                            std::to_string(static_cast<int>(kMaxIntrinsicsValue)) + " px");
  }
  if (k.width < 0 || k.height < 0) throw Error(origin, "negative image size");
  k.origin = origin;
  return k;
}

namespace {

IntrinsicsSpec checked(const IntrinsicsSpec& k, const fs::path& file) {
  return checkedIntrinsics(k, file.string());
}

// An optional image size of an Open3D intrinsics JSON: a whole number of pixels below 10⁶ (a float
// far beyond int would not convert), 0 when absent.
int imageSizeField(const nlohmann::json& j, const char* name, const fs::path& file) {
  const auto it = j.find(name);
  if (it == j.end()) return 0;
  const auto size = detail::wholeNumberIn(*it, 0, 999999);
  if (!size) {
    throw Error(file.string(), std::string(name) + " must be a whole number of pixels below 1e6");
  }
  return static_cast<int>(*size);
}

IntrinsicsSpec readOpen3dJson(const fs::path& file) {
  const std::string text = readInputFile(file.string(), kMaxIntrinsicsBytes, "intrinsics file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
    const auto& m = j.at("intrinsic_matrix");  // column-major 3x3
    if (!m.is_array() || m.size() != 9)
      throw Error(file.string(), "intrinsic_matrix needs 9 numbers");
    IntrinsicsSpec k;
    k.fx = m[0].get<double>();
    k.fy = m[4].get<double>();
    k.cx = m[6].get<double>();
    k.cy = m[7].get<double>();
    k.width = imageSizeField(j, "width", file);
    k.height = imageSizeField(j, "height", file);
    return checked(k, file);
  } catch (const nlohmann::json::exception& e) {
    throw Error(file.string(), std::string("not an Open3D intrinsics JSON: ") + e.what());
  }
}

bool isWholeNumber(double v) {
  return v >= 0 && std::floor(v) == v && v < 1e6;
}

}  // namespace

IntrinsicsSpec readIntrinsicsFile(const fs::path& file) {
  if (lower(file.extension().string()) == ".json") return readOpen3dJson(file);
  const std::vector<double> v = readNumbers(file, kMaxIntrinsicsBytes);
  IntrinsicsSpec k;
  if (v.size() == 4 || v.size() == 6) {
    k.fx = v[0];
    k.fy = v[1];
    k.cx = v[2];
    k.cy = v[3];
    if (v.size() == 6) {
      if (!isWholeNumber(v[4]) || !isWholeNumber(v[5])) {
        throw Error(file.string(), "width and height must be whole numbers");
      }
      k.width = static_cast<int>(v[4]);
      k.height = static_cast<int>(v[5]);
    }
  } else if (v.size() == 9) {
    // Row-major camera matrix [fx 0 cx; 0 fy cy; 0 0 1].
    if (v[1] != 0 || v[3] != 0 || v[6] != 0 || v[7] != 0 || v[8] != 1) {
      throw Error(file.string(), "not a 3x3 camera matrix [fx 0 cx; 0 fy cy; 0 0 1]");
    }
    k.fx = v[0];
    k.cx = v[2];
    k.fy = v[4];
    k.cy = v[5];
  } else {
    throw Error(file.string(),
                "expected 'fx fy cx cy [width height]' or a 3x3 camera matrix, got " +
                    std::to_string(v.size()) + " numbers");
  }
  return checked(k, file);
}

std::optional<IntrinsicsSpec> chooseIntrinsics(
    const SourceOptions& options, const fs::path& folder,
    const std::optional<IntrinsicsSpec>& reader_default) {
  if (options.intrinsics) {
    IntrinsicsSpec k;
    k.fx = (*options.intrinsics)[0];
    k.fy = (*options.intrinsics)[1];
    k.cx = (*options.intrinsics)[2];
    k.cy = (*options.intrinsics)[3];
    return checkedIntrinsics(k, "--intrinsics");
  }
  if (!options.intrinsics_file.empty()) return readIntrinsicsFile(options.intrinsics_file);
  if (!folder.empty()) {
    for (const char* name : {"intrinsics.txt", "camera-intrinsics.txt", "intrinsics.json"}) {
      std::error_code ec;
      if (fs::is_regular_file(folder / name, ec)) return readIntrinsicsFile(folder / name);
    }
  }
  return reader_default;
}

IntrinsicsSpec chooseIntrinsicsOrDefault(const SourceOptions& options, const fs::path& folder,
                                         const std::optional<IntrinsicsSpec>& reader_default,
                                         Warnings& warnings) {
  if (auto k = chooseIntrinsics(options, folder, reader_default)) return *k;
  warnings.add(folder.string() +
               ": no intrinsics given; using the PrimeSense default fx=fy=525 cx=319.5 cy=239.5 "
               "(pass --intrinsics fx,fy,cx,cy or --intrinsics-file)");
  return primeSenseDefault();
}

}  // namespace segcat::io
