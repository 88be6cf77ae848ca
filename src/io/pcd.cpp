// Organized PCD clouds (one file or a folder of them) through PCL's io. The only file that
// includes PCL headers (they compile slowly and must stay out of the public headers).
#include "io/detail.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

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

 private:
  void load(const fs::path& file) {
    // PCL's reader trusts the header (a garbage file crashes it), so check the header and the
    // data size first.
    pcl::PCDReader reader;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, data_type = 0;
    unsigned int data_index = 0;
    int status = -1;
    try {
      status = reader.readHeader(file.string(), cloud_, origin, orientation, version, data_type,
                                 data_index);
    } catch (const std::exception& e) {
      throw Error(file.string(), std::string("cannot read PCD: ") + e.what());
    }
    if (status < 0 || cloud_.fields.empty() || cloud_.point_step == 0 ||
        static_cast<std::size_t>(cloud_.width) * cloud_.height == 0) {
      throw Error(file.string(), "cannot read PCD (corrupted header)");
    }
    if (cloud_.height <= 1) {
      throw Error(file.string(), "cloud is not organized (height " + std::to_string(cloud_.height) +
                                     "); organized clouds (width x height images) are required");
    }
    const std::size_t needed =
        static_cast<std::size_t>(cloud_.width) * cloud_.height * cloud_.point_step;
    std::error_code ec;
    const std::size_t file_size = fs::file_size(file, ec);
    if (data_type == 1 && file_size < data_index + needed) {  // binary
      throw Error(file.string(), "cannot read PCD (data shorter than its header says)");
    }
    if (data_type == 2) {  // binary_compressed: uint32 compressed size, uint32 size, LZF data
      std::ifstream in(file, std::ios::binary);
      in.seekg(data_index);
      std::uint32_t sizes[2] = {0, 0};
      in.read(reinterpret_cast<char*>(sizes), sizeof sizes);
      if (!in || file_size < data_index + 8 + std::size_t{sizes[0]} || sizes[1] < needed) {
        throw Error(file.string(), "cannot read PCD (compressed data truncated)");
      }
    }
    try {
      status = reader.read(file.string(), cloud_, origin, orientation, version);
    } catch (const std::exception& e) {
      throw Error(file.string(), std::string("cannot read PCD: ") + e.what());
    }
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
  // PCL reports read errors on stderr as well; ours (one line, naming the file) suffice.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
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
