// Organized PCD clouds (one file or a folder of them) through PCL's PCD reader, in the PCL io
// module (src/pcl_io). The io file that includes PCL headers (they compile slowly and must stay out
// of the public headers).
#include "io/detail.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>

#include "core/module.hpp"
#include "pcl_io/pcl_io_api.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>

namespace segcat::io {

std::vector<fs::path> listPcdFiles(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return {path};
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(path, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_regular_file(ec) && lower(it->path().extension().string()) == ".pcd") {
      files.push_back(it->path());
    }
  }
  std::sort(files.begin(), files.end(), [&path](const fs::path& a, const fs::path& b) {
    return naturalLess(a.lexically_relative(path).string(), b.lexically_relative(path).string());
  });
  return files;
}

#if SEGCAT_WITH_PCL
}  // namespace segcat::io

namespace segcat::detail {

const pcl_io::Api& pclIo() {
  return loadModuleApi<pcl_io::Api>("SEGCAT_PCL_IO",
                                    {SEGCAT_PCL_IO_BUILD_PATH, SEGCAT_PCL_IO_INSTALL_PATH},
                                    "segcat_pcl_io_api", "PCL io module");
}

}  // namespace segcat::detail

namespace segcat::io {
namespace {

constexpr double kAssumedFrameRate = 30.0;  // Hz, when a file name carries no timestamp
constexpr std::size_t kMinPointsForIntrinsics = 100;
constexpr double kMaxIntrinsicsResidual = 1.0;  // px rms: above, the cloud is not a pinhole image

// Least-squares pinhole fit u = fx*x/z + cx, v = fy*y/z + cy over the valid points of an organized
// cloud (u, v = column, row). Returns nullopt with too few points; `rms` gets the residual in px.
std::optional<IntrinsicsSpec> estimateIntrinsics(const float* xyz_base, std::size_t point_step,
                                                 int width, int height, double& rms) {
  double n = 0, sa = 0, saa = 0, su = 0, sau = 0, suu = 0, sb = 0, sbb = 0, sv = 0, sbv = 0,
         svv = 0;
  const auto* base = reinterpret_cast<const unsigned char*>(xyz_base);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      float p[3];
      std::memcpy(p, base + (static_cast<std::size_t>(r) * width + c) * point_step, sizeof p);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !(p[2] > 0) || !std::isfinite(p[2]))
        continue;
      const double a = p[0] / p[2], b = p[1] / p[2];
      n += 1;
      sa += a, saa += a * a, su += c, sau += a * c, suu += static_cast<double>(c) * c;
      sb += b, sbb += b * b, sv += r, sbv += b * r, svv += static_cast<double>(r) * r;
    }
  }
  if (n < kMinPointsForIntrinsics) return std::nullopt;
  const double var_a = saa - sa * sa / n, cov_au = sau - sa * su / n, var_u = suu - su * su / n;
  const double var_b = sbb - sb * sb / n, cov_bv = sbv - sb * sv / n, var_v = svv - sv * sv / n;
  if (var_a <= 0 || var_b <= 0) return std::nullopt;
  IntrinsicsSpec k;
  k.fx = cov_au / var_a;
  k.cx = (su - k.fx * sa) / n;
  k.fy = cov_bv / var_b;
  k.cy = (sv - k.fy * sb) / n;
  k.width = width;
  k.height = height;
  k.origin = "estimated from the organized XYZ";
  const double residual =
      std::max(0.0, var_u - k.fx * cov_au) + std::max(0.0, var_v - k.fy * cov_bv);
  rms = std::sqrt(residual / n);
  if (!(k.fx > 0) || !(k.fy > 0)) return std::nullopt;
  return k;
}

const pcl::PCLPointField* findField(const pcl::PCLPointCloud2& cloud, const char* name) {
  for (const auto& f : cloud.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

class PcdSource final : public FrameSource {
 public:
  PcdSource(fs::path path, std::vector<fs::path> files, std::optional<IntrinsicsSpec> intrinsics)
      : path_(std::move(path)), files_(std::move(files)), intrinsics_(std::move(intrinsics)) {}

  bool next(RgbdFrame& frame) override {
    if (position_ >= files_.size()) return false;
    const fs::path& file = files_[position_];
    load(file);
    const int width = static_cast<int>(cloud_.width), height = static_cast<int>(cloud_.height);
    const pcl::PCLPointField* x = findField(cloud_, "x");
    const pcl::PCLPointField* y = findField(cloud_, "y");
    const pcl::PCLPointField* z = findField(cloud_, "z");
    for (const pcl::PCLPointField* f : {x, y, z}) {
      if (f == nullptr || f->datatype != pcl::PCLPointField::FLOAT32) {
        throw Error(file.string(), "no float x y z fields");
      }
    }
    if (y->offset != x->offset + 4 || z->offset != x->offset + 8) {
      throw Error(file.string(), "x y z fields are not consecutive floats");
    }
    const pcl::PCLPointField* rgb = findField(cloud_, "rgb");
    if (rgb == nullptr) rgb = findField(cloud_, "rgba");
    if (rgb != nullptr && rgb->datatype != pcl::PCLPointField::FLOAT32 &&
        rgb->datatype != pcl::PCLPointField::UINT32 && rgb->datatype != pcl::PCLPointField::INT32) {
      throw Error(file.string(), "rgb/rgba field is not a packed 32-bit colour");
    }
    if (rgb == nullptr && !warned_no_color_) {
      warnings_.add(file.string() + ": no rgb/rgba field; colour set to grey");
      warned_no_color_ = true;
    }
    const std::size_t step = cloud_.point_step;
    frame.depth.create(height, width, CV_32F);
    frame.color.create(height, width, CV_8UC3);
    const unsigned char* data = cloud_.data.data();
    for (int r = 0; r < height; ++r) {
      auto* depth = frame.depth.ptr<float>(r);
      auto* color = frame.color.ptr<unsigned char>(r);
      for (int c = 0; c < width; ++c) {
        const unsigned char* point = data + (static_cast<std::size_t>(r) * width + c) * step;
        float zv;
        std::memcpy(&zv, point + z->offset, sizeof zv);
        depth[c] = std::isfinite(zv) && zv > 0 ? zv : 0.0f;
        if (rgb != nullptr) {
          // rgb (float-packed) and rgba (uint32 0xAARRGGBB) share the little-endian byte layout
          // B, G, R, A.
          std::memcpy(color + 3 * c, point + rgb->offset, 3);
        } else {
          color[3 * c] = color[3 * c + 1] = color[3 * c + 2] = 128;
        }
      }
    }
    if (intrinsics_) {
      frame.intrinsics = intrinsics_->forImage(width, height);
    } else {
      double rms = 0.0;
      const auto k = estimateIntrinsics(reinterpret_cast<const float*>(data + x->offset), step,
                                        width, height, rms);
      if (!k) {
        if (!warned_estimate_) {
          warnings_.add(file.string() +
                        ": too few valid points to estimate intrinsics; using the "
                        "PrimeSense default (pass --intrinsics)");
          warned_estimate_ = true;
        }
        frame.intrinsics = primeSenseDefault().forImage(width, height);
      } else {
        if (rms > kMaxIntrinsicsResidual && !warned_estimate_) {
          warnings_.add(file.string() +
                        ": the XYZ is not a pinhole image of its grid (fit residual " +
                        std::to_string(rms) + " px); estimated intrinsics are approximate");
          warned_estimate_ = true;
        }
        frame.intrinsics = k->forImage(width, height);
      }
    }
    const std::string stem = file.stem().string();
    frame.timestamp =
        timestampFromName(stem).value_or(static_cast<double>(position_) / kAssumedFrameRate);
    frame.world_from_camera.reset();
    frame.name = stem;
    frame.index = static_cast<int>(position_);
    ++position_;
    return true;
  }

  bool skip() override {
    if (position_ >= files_.size()) return false;
    ++position_;
    return true;
  }

  std::optional<std::size_t> size() const override { return files_.size(); }
  std::string name() const override { return path_.string(); }
  std::string format() const override { return "pcd"; }
  std::vector<std::string> warnings() const override { return warnings_.all(); }
  std::string intrinsicsOrigin() const override {
    return intrinsics_ ? intrinsics_->origin : "estimated from the organized XYZ (per cloud)";
  }

 private:
  // PCL's readHeader allocates POINTS x point_step bytes as soon as it reads the POINTS line, so
  // the sizes a header claims are checked against the file's size first, from our own reading of
  // the header: the raw data cannot be longer than the file (binary), each ascii number takes at
  // least two bytes, LZF expands at most ~90 times (binary_compressed). The header is read as PCL
  // reads it: keys and DATA types match by prefix ("WIDTHS" is WIDTH, "binaryx" binary, any other
  // DATA type ascii), every POINTS line allocates, with the point size known at that line (a
  // FIELDS line sets 4 bytes per field), and a DATA line does not end the header: PCL reads on
  // while the lines start with a header key, so a "POINTS" line after DATA allocates too.
  static void precheckHeader(const fs::path& file, std::size_t file_size) {
    std::ifstream in(file, std::ios::binary);
    std::string line;
    unsigned long long width = 0, height = 0, points = 0;
    long double step = 0, values = 0;  // sizes multiply beyond 64 bits: no wrap, no cap
    std::vector<unsigned long long> sizes, counts;
    std::string data;
    bool have_data = false;
    std::size_t header_bytes = 0, data_end = 0;
    // Every number of these lines must be a whole non-negative number ("WIDTH -3" is not).
    const auto wholeNumber = [&file](const std::string& key, const std::string& token) {
      unsigned long long v = 0;
      const auto [ptr, err] = std::from_chars(token.data(), token.data() + token.size(), v);
      if (err != std::errc() || ptr != token.data() + token.size()) {
        throw Error(file.string(), "cannot read PCD (corrupted header: " + key + " '" +
                                       token.substr(0, 32) + "')");
      }
      return v;
    };
    // The largest point size and value count the header has had so far (a later SIZE line may
    // shrink them, after a POINTS line has allocated).
    const auto updateStep = [&] {
      long double now_step = 0, now_values = 0;
      for (std::size_t i = 0; i < sizes.size(); ++i) {
        const unsigned long long count = i < counts.size() ? std::max(1ull, counts[i]) : 1ull;
        now_step += static_cast<long double>(sizes[i]) * static_cast<long double>(count);
        now_values += static_cast<long double>(count);
      }
      step = std::max(step, now_step);
      values = std::max(values, now_values);
    };
    const auto is = [](const std::string& key, const char* name) {
      return key.rfind(name, 0) == 0;
    };
    // Before DATA the header must end within 64 KiB; after it, the lines PCL still reads are
    // bounded by the file (≤ kMaxImageBytes), one line in memory at a time, as in PCL.
    while ((have_data || header_bytes < (64u << 10)) && std::getline(in, line)) {
      header_bytes += line.size() + 1;
      std::istringstream fields(line);
      std::string key, token;
      fields >> key;
      if (key.empty() || key[0] == '#') continue;
      if (is(key, "FIELDS") || is(key, "COLUMNS")) {
        sizes.clear();
        counts.clear();
        while (fields >> token) sizes.push_back(4);
        updateStep();
      } else if (is(key, "SIZE")) {
        sizes.clear();
        while (fields >> token) sizes.push_back(wholeNumber("SIZE", token));
        updateStep();
      } else if (is(key, "COUNT")) {
        counts.clear();
        while (fields >> token) counts.push_back(wholeNumber("COUNT", token));
        updateStep();
      } else if (is(key, "WIDTH")) {
        if (fields >> token) width = std::max(width, wholeNumber("WIDTH", token));
      } else if (is(key, "HEIGHT")) {
        if (fields >> token) height = std::max(height, wholeNumber("HEIGHT", token));
      } else if (is(key, "POINTS")) {
        if (fields >> token) points = std::max(points, wholeNumber("POINTS", token));
      } else if (is(key, "DATA")) {
        data.clear();
        fields >> data;
        have_data = true;
        data_end = header_bytes;
      } else if (have_data && !is(key, "VERSION") && !is(key, "TYPE") && !is(key, "VIEWPOINT")) {
        break;  // the first line after DATA that is no header line: PCL stops here
      }
    }
    // Without a DATA line PCL reads to the end of the file, allocating at every POINTS line.
    if (!have_data || data.empty()) {
      throw Error(file.string(), "cannot read PCD (corrupted header: no DATA line in the first " +
                                     byteSize(64u << 10) + ")");
    }
    const std::string kind = is(data, "binary_compressed") ? "binary_compressed"
                             : is(data, "binary")          ? "binary"
                                                           : "ascii";
    const long double count_points =
        std::max(static_cast<long double>(points),
                 static_cast<long double>(width) * static_cast<long double>(height));
    const long double claimed = count_points * step;
    const std::size_t body = file_size > data_end ? file_size - data_end : 0;
    const auto claim = [&] {
      const std::string what =
          static_cast<long double>(points) > static_cast<long double>(width) * height
              ? std::to_string(points)
              : std::to_string(width) + "x" + std::to_string(height);
      return "cannot read PCD (header claims " + what + " points of " +
             std::to_string(static_cast<unsigned long long>(std::min(step, 1e18L))) +
             " bytes, more than ";
    };
    if (claimed > static_cast<long double>(kMaxImageBytes)) {
      throw Error(file.string(), claim() + byteSize(kMaxImageBytes) + ")");
    }
    const bool too_short = (kind == "binary" && claimed > body) ||
                           (kind == "ascii" && count_points * values * 2 > body + 1.0L) ||
                           (kind == "binary_compressed" && claimed > 100.0L * body + 4096.0L);
    if (too_short) {
      throw Error(file.string(),
                  claim() + "the " + std::to_string(file_size) + "-byte file can hold)");
    }
  }

  // An ascii body must hold exactly width x height x (sum of COUNT) numbers (nan allowed): PCL
  // reads a non-numeric field as "no reading" and a missing one as garbage.
  void checkAsciiBody(const fs::path& file, std::size_t data_index) const {
    const std::string text = readInputFile(file.string(), kMaxImageBytes, "PCD file");
    std::size_t per_point = 0;
    for (const auto& f : cloud_.fields) per_point += std::max<std::uint32_t>(f.count, 1);
    const std::size_t expected = per_point * cloud_.width * cloud_.height;
    std::size_t tokens = 0, line = 1;
    std::size_t i = text.find('\n', data_index > 0 ? data_index - 1 : 0);
    i = i == std::string::npos ? text.size() : i + 1;  // the body starts after the DATA line
    while (i < text.size()) {
      const char c = text[i];
      if (c == '\n') ++line;
      if (std::isspace(static_cast<unsigned char>(c)) != 0) {
        ++i;
        continue;
      }
      std::size_t end = i;
      while (end < text.size() && std::isspace(static_cast<unsigned char>(text[end])) == 0) ++end;
      const std::string_view token(text.data() + i, end - i);
      double value = 0.0;
      const char* first = token.data() + (token.front() == '+' ? 1 : 0);
      const auto [ptr, err] = std::from_chars(first, token.data() + token.size(), value);
      if (err != std::errc() || ptr != token.data() + token.size()) {  // "nan" parses as NaN
        throw Error(file.string(), "data line " + std::to_string(line) + ": '" +
                                       std::string(token.substr(0, 32)) + "' is not a number");
      }
      if (++tokens > expected) break;
      i = end;
    }
    if (tokens != expected) {
      throw Error(file.string(), "cannot read PCD (ascii data has " +
                                     std::string(tokens > expected ? "more" : "fewer") +
                                     " numbers than the header's " + std::to_string(expected) +
                                     ")");
    }
  }

  void load(const fs::path& file) {
    // PCL's reader trusts the header (a garbage file crashes it, a FIFO blocks it, a header of
    // 20000x20000 points allocates gigabytes), so check the file, the header and the data size
    // against the file's size first.
    requireRegularFile(file.string(), "PCD file");
    std::error_code ec;
    const std::uintmax_t file_size = fs::file_size(file, ec);
    if (ec) throw Error(file.string(), "cannot read PCD: " + ec.message());
    if (file_size > kMaxImageBytes) {
      throw Error(file.string(), "PCD file larger than " + byteSize(kMaxImageBytes));
    }
    precheckHeader(file, static_cast<std::size_t>(file_size));
    const pcl_io::Api& pcl = detail::pclIo();
    int data_type = 0;
    unsigned int data_index = 0;
    std::string error;
    int status = pcl.readHeader(file.string(), cloud_, data_type, data_index, error);
    if (!error.empty()) throw Error(file.string(), "cannot read PCD: " + error);
    if (status < 0 || cloud_.fields.empty() || cloud_.point_step == 0 ||
        static_cast<std::size_t>(cloud_.width) * cloud_.height == 0 || data_index > file_size) {
      throw Error(file.string(), "cannot read PCD (corrupted header)");
    }
    if (cloud_.height <= 1) {
      throw Error(file.string(), "cloud is not organized (height " + std::to_string(cloud_.height) +
                                     "); organized clouds (width x height images) are required");
    }
    const std::size_t needed =
        static_cast<std::size_t>(cloud_.width) * cloud_.height * cloud_.point_step;
    // PCL sizes the data at the POINTS line and reads the body by the last FIELDS/SIZE/COUNT
    // lines (also ones past DATA): a header whose point size changed after POINTS makes PCL read
    // past its buffer, and a field outside the point past each point.
    if (cloud_.data.size() != needed) {
      throw Error(file.string(),
                  "cannot read PCD (corrupted header: " + std::to_string(cloud_.data.size()) +
                      " bytes of data for " + std::to_string(needed) + ")");
    }
    for (const pcl::PCLPointField& f : cloud_.fields) {
      const std::size_t size = pcl::getFieldSize(f.datatype);
      if (size == 0 ||
          std::size_t{f.offset} + size * std::max<std::size_t>(f.count, 1) > cloud_.point_step) {
        throw Error(file.string(),
                    "cannot read PCD (corrupted header: field '" + f.name.substr(0, 32) + "')");
      }
    }
    const std::size_t body = static_cast<std::size_t>(file_size) - data_index;
    if (data_type == 0) {  // ascii
      checkAsciiBody(file, data_index);
    } else if (data_type == 1 && body < needed) {  // binary
      throw Error(file.string(), "cannot read PCD (data shorter than its header says)");
    } else if (data_type == 2) {  // binary_compressed: uint32 compressed size, uint32 size, LZF
      std::ifstream in(file, std::ios::binary);
      in.seekg(data_index);
      std::uint32_t sizes[2] = {0, 0};
      in.read(reinterpret_cast<char*>(sizes), sizeof sizes);
      if (!in || body < 8 + std::size_t{sizes[0]} || sizes[1] < needed) {
        throw Error(file.string(), "cannot read PCD (compressed data truncated)");
      }
      if (sizes[1] != needed) {
        throw Error(file.string(), "cannot read PCD (uncompressed size " +
                                       std::to_string(sizes[1]) + " differs from the header's " +
                                       std::to_string(needed) + " bytes)");
      }
    }
    status = pcl.read(file.string(), cloud_, error);
    if (!error.empty()) throw Error(file.string(), "cannot read PCD: " + error);
    if (status < 0) throw Error(file.string(), "cannot read PCD (corrupted data)");
    if (cloud_.data.size() < needed || cloud_.point_step < 12) {
      throw Error(file.string(), "cannot read PCD (data shorter than its header says)");
    }
  }

  fs::path path_;
  std::vector<fs::path> files_;
  std::optional<IntrinsicsSpec> intrinsics_;
  Warnings warnings_;
  pcl::PCLPointCloud2 cloud_;
  std::size_t position_ = 0;
  bool warned_no_color_ = false;
  bool warned_estimate_ = false;
};

}  // namespace

std::unique_ptr<FrameSource> openPcd(const fs::path& path, const SourceOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string(), "no such file or folder");
  std::vector<fs::path> files = listPcdFiles(path);
  if (files.empty()) throw Error(path.string(), "no .pcd files");
  const fs::path folder = fs::is_directory(path, ec) ? path : path.parent_path();
  auto k = chooseIntrinsics(options, folder, std::nullopt);
  if (options.depth_scale || !options.depth_encoding.empty()) {
    throw Error(path.string(),
                "--depth-scale and --depth-encoding do not apply to PCD (z is metres)");
  }
  return std::make_unique<PcdSource>(path, std::move(files), std::move(k));
}
#else
std::unique_ptr<FrameSource> openPcd(const fs::path& path, const SourceOptions&) {
  throw Error(path.string(), "PCD input needs segcat built with PCL (SEGCAT_WITH_PCL)");
}
#endif

}  // namespace segcat::io
