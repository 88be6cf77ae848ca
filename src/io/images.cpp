// The one colour-image and depth-image decoder used by every image-based reader.
#include "io/detail.hpp"
#include "io/image_codec.hpp"
#include "segcat/output.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>

namespace segcat::io {

DepthDecoding depthDecoding(const SourceOptions& options, double default_units_per_metre) {
  DepthDecoding d;
  d.units_per_metre = options.depth_scale.value_or(default_units_per_metre);
  if (options.depth_encoding == "nyu-raw") {
    d.encoding = DepthDecoding::Encoding::kNyuRaw;
  } else if (options.depth_encoding == "sun") {
    d.encoding = DepthDecoding::Encoding::kSun;
    d.units_per_metre = options.depth_scale.value_or(1000.0);  // SUN RGB-D stores millimetres
  } else if (!options.depth_encoding.empty()) {
    throw Error("--depth-encoding",
                "unknown encoding '" + options.depth_encoding + "' (expected nyu-raw or sun)");
  }
  if (!(d.units_per_metre > 0) || !std::isfinite(d.units_per_metre)) {
    throw Error("--depth-scale", "must be a positive number");
  }
  return d;
}

namespace {

bool hasSuffixMarker(const std::vector<unsigned char>& bytes, std::size_t size,
                     const unsigned char* marker, std::size_t marker_size, std::size_t window) {
  const std::size_t from = size > window ? size - window : 0;
  const auto end = bytes.begin() + static_cast<std::ptrdiff_t>(size);
  return std::search(bytes.begin() + static_cast<std::ptrdiff_t>(from), end, marker,
                     marker + marker_size) != end;
}

// 65536-entry table raw value -> metres for one 16-bit decoding.
void buildTable(const DepthDecoding& d, std::vector<float>& table) {
  table.resize(65536);
  for (std::uint32_t raw = 0; raw < 65536; ++raw) {
    double metres = 0.0;
    switch (d.encoding) {
      case DepthDecoding::Encoding::kScaled:
        // 65535 is the saturation/invalid code of Kinect-style 16-bit depth (7-Scenes).
        metres = raw == 65535 ? 0.0 : raw / d.units_per_metre;
        break;
      case DepthDecoding::Encoding::kSun: {
        // SUN RGB-D: 16-bit rotate right by 3, then millimetres.
        const std::uint32_t v = ((raw >> 3) | (raw << 13)) & 0xFFFFu;
        metres = v == 65535 ? 0.0 : v / d.units_per_metre;
        break;
      }
      case DepthDecoding::Encoding::kNyuRaw: {
        // NYU v2 raw: little-endian disparity in a (big-endian by spec) PGM, so OpenCV's reader
        // hands us the bytes swapped. metres = 351.3 / (1092.5 - d) (NYU toolbox).
        const double disparity = static_cast<double>(((raw >> 8) | (raw << 8)) & 0xFFFFu);
        metres = 351.3 / (1092.5 - disparity);
        break;
      }
    }
    table[raw] = std::isfinite(metres) && metres > 0.0 ? static_cast<float>(metres) : 0.0f;
  }
}

// Width and height from a PNG's IHDR or a JPEG's start-of-frame, before anything is decoded;
// nullopt for other formats (OpenCV's own limit applies to them).
std::optional<cv::Size> declaredImageSize(const std::vector<unsigned char>& b, std::size_t n) {
  const auto be16 = [&b](std::size_t i) { return (b[i] << 8) | b[i + 1]; };
  const auto be32 = [&b](std::size_t i) -> long long {
    return (static_cast<long long>(b[i]) << 24) | (b[i + 1] << 16) | (b[i + 2] << 8) | b[i + 3];
  };
  if (n >= 24 && b[0] == 0x89 && b[1] == 'P' && std::memcmp(&b[12], "IHDR", 4) == 0) {
    const long long w = be32(16), h = be32(20);
    return cv::Size(static_cast<int>(std::min(w, 1LL << 30)),
                    static_cast<int>(std::min(h, 1LL << 30)));
  }
  if (n >= 4 && b[0] == 0xFF && b[1] == 0xD8) {
    std::size_t i = 2;
    while (i + 9 < n && b[i] == 0xFF) {
      const int marker = b[i + 1];
      const bool sof =
          marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) return cv::Size(be16(i + 7), be16(i + 5));
      if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {
        i += 2;
        continue;
      }
      i += 2 + static_cast<std::size_t>(be16(i + 2));
    }
  }
  return std::nullopt;
}

}  // namespace

void ImageDecoder::read(const fs::path& file, int flags, cv::Mat& out) {
  {
    std::error_code ec;
    if (!fs::exists(file, ec)) throw Error(file.string(), "no such file");
  }
  requireRegularFile(file.string(), "image file");
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw Error(file.string(), "cannot open for reading");
  const std::streamsize size = in.tellg();
  if (size <= 0) throw Error(file.string(), "empty file");
  if (static_cast<std::uintmax_t>(size) > kMaxImageBytes) {
    throw Error(file.string(), "image file larger than " + byteSize(kMaxImageBytes));
  }
  bytes_.resize(static_cast<std::size_t>(size));
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(bytes_.data()), size)) {
    throw Error(file.string(), "read error");
  }
  const auto n = static_cast<std::size_t>(size);
  // Decoders accept some truncated files silently (libjpeg pads with grey): check the end markers.
  static constexpr unsigned char kPng[] = {0x89, 'P', 'N', 'G'};
  static constexpr unsigned char kPngEnd[] = {'I', 'E', 'N', 'D'};
  static constexpr unsigned char kJpegEnd[] = {0xFF, 0xD9};
  if (n >= 4 && std::memcmp(bytes_.data(), kPng, 4) == 0 &&
      !hasSuffixMarker(bytes_, n, kPngEnd, 4, 64)) {
    throw Error(file.string(), "truncated PNG (no IEND chunk)");
  }
  if (n >= 2 && bytes_[0] == 0xFF && bytes_[1] == 0xD8 &&
      !hasSuffixMarker(bytes_, n, kJpegEnd, 2, 4096)) {
    throw Error(file.string(), "truncated JPEG (no end-of-image marker)");
  }
  if (const auto size = declaredImageSize(bytes_, n)) {
    if (size->width <= 0 || size->height <= 0 ||
        static_cast<double>(size->width) * size->height > kMaxImagePixels) {
      throw Error(file.string(), "header declares " + std::to_string(size->width) + "x" +
                                     std::to_string(size->height) + " pixels (at most " +
                                     std::to_string(static_cast<int>(kMaxImagePixels / 1e6)) +
                                     " million are read)");
    }
  }
  decodeImage(bytes_, flags, out, file.string());
}

void ImageDecoder::readColor(const fs::path& file, cv::Mat& color) {
  read(file, cv::IMREAD_COLOR, color);  // always 8-bit BGR
}

void ImageDecoder::readDepth(const fs::path& file, const DepthDecoding& decoding, cv::Mat& depth) {
  read(file, cv::IMREAD_UNCHANGED, raw_);
  convertDepth(raw_, decoding, depth, file.string());
}

void ImageDecoder::convertDepth(const cv::Mat& raw, const DepthDecoding& decoding, cv::Mat& depth,
                                const std::string& where) {
  if (raw.channels() != 1) {
    throw Error(where,
                "depth image has " + std::to_string(raw.channels()) + " channels (expected 1)");
  }
  depth.create(raw.size(), CV_32F);
  switch (raw.depth()) {
    case CV_8U:
      throw Error(where, "8-bit depth image (a 16-bit depth image is required)");
    case CV_16U: {
      if (table_decoding_.encoding != decoding.encoding ||
          table_decoding_.units_per_metre != decoding.units_per_metre || table_.empty()) {
        buildTable(decoding, table_);
        table_decoding_ = decoding;
      }
      const float* table = table_.data();
      for (int r = 0; r < raw.rows; ++r) {
        const auto* in = raw.ptr<std::uint16_t>(r);
        auto* out = depth.ptr<float>(r);
        for (int c = 0; c < raw.cols; ++c) out[c] = table[in[c]];
      }
      break;
    }
    case CV_32F:
      if (decoding.encoding != DepthDecoding::Encoding::kScaled) {
        throw Error(where, "float depth image cannot have a --depth-encoding");
      }
      // Float depth images hold metres already.
      for (int r = 0; r < raw.rows; ++r) {
        const auto* in = raw.ptr<float>(r);
        auto* out = depth.ptr<float>(r);
        for (int c = 0; c < raw.cols; ++c) out[c] = std::isfinite(in[c]) && in[c] > 0 ? in[c] : 0.f;
      }
      break;
    default:
      throw Error(where, "unsupported depth image type (expected 16-bit unsigned)");
  }
}

}  // namespace segcat::io

namespace segcat {

cv::Mat readImage(const std::filesystem::path& file, int flags) {
  io::ImageDecoder decoder;
  cv::Mat image;
  decoder.read(file, flags, image);
  return image;
}

}  // namespace segcat
