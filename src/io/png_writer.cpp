#include "io/png_writer.hpp"

#include "core/buffers.hpp"

#include <libdeflate.h>

#include <array>
#include <cstring>
#include <memory>
#include <new>

namespace segcat::io {
namespace {

constexpr int kDeflateLevel = 1;  // libdeflate's fastest; higher levels: 5-10 % smaller, 2x slower
constexpr std::uint8_t kFilterSub = 1;

struct CompressorDeleter {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

// One compressor and filtered-rows buffer per thread.
struct ThreadBuffers {
  std::unique_ptr<libdeflate_compressor, CompressorDeleter> compressor{
      libdeflate_alloc_compressor(kDeflateLevel)};
  std::vector<std::uint8_t> rows;
};

void put32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}

// Appends a chunk: length, type, data, CRC of type and data.
void appendChunk(std::vector<std::uint8_t>& png, const char (&type)[5], const std::uint8_t* data,
                 std::size_t size) {
  const std::size_t start = png.size();
  png.resize(start + 12 + size);
  std::uint8_t* p = png.data() + start;
  put32(p, static_cast<std::uint32_t>(size));
  std::memcpy(p + 4, type, 4);
  if (size > 0) std::memcpy(p + 8, data, size);
  put32(p + 8 + size, libdeflate_crc32(0, p + 4, size + 4));
}

// One image row as a PNG scanline with the SUB filter (each byte minus the byte one pixel to its
// left, modulo 256): the filter byte, then the samples (RGB order, 16-bit big-endian).
void filterRow(const cv::Mat& image, int y, std::uint8_t* out) {
  const int w = image.cols;
  out[0] = kFilterSub;
  std::uint8_t* d = out + 1;
  if (image.type() == CV_16UC1) {
    const auto* s = image.ptr<std::uint16_t>(y);
    d[0] = static_cast<std::uint8_t>(s[0] >> 8);
    d[1] = static_cast<std::uint8_t>(s[0]);
    for (int x = 1; x < w; ++x) {
      d[2 * x] = static_cast<std::uint8_t>((s[x] >> 8) - (s[x - 1] >> 8));
      d[2 * x + 1] = static_cast<std::uint8_t>(s[x] - s[x - 1]);
    }
  } else if (image.type() == CV_8UC3) {
    const std::uint8_t* s = image.ptr<std::uint8_t>(y);  // BGR
    d[0] = s[2];
    d[1] = s[1];
    d[2] = s[0];
    for (int x = 1; x < w; ++x) {
      d[3 * x] = static_cast<std::uint8_t>(s[3 * x + 2] - s[3 * x - 1]);
      d[3 * x + 1] = static_cast<std::uint8_t>(s[3 * x + 1] - s[3 * x - 2]);
      d[3 * x + 2] = static_cast<std::uint8_t>(s[3 * x] - s[3 * x - 3]);
    }
  } else {
    const std::uint8_t* s = image.ptr<std::uint8_t>(y);
    d[0] = s[0];
    for (int x = 1; x < w; ++x) d[x] = static_cast<std::uint8_t>(s[x] - s[x - 1]);
  }
}

}  // namespace

bool pngEncodable(const cv::Mat& image) {
  const int t = image.type();
  return !image.empty() && image.dims == 2 && (t == CV_8UC1 || t == CV_8UC3 || t == CV_16UC1);
}

void encodePng(const cv::Mat& image, std::vector<std::uint8_t>& png) {
  thread_local ThreadBuffers buffers;
  if (!buffers.compressor) throw std::bad_alloc();
  const std::size_t row_bytes = image.cols * image.elemSize() + 1;
  const std::size_t raw_size = row_bytes * static_cast<std::size_t>(image.rows);
  detail::reserveGrowing(buffers.rows, raw_size);
  buffers.rows.resize(raw_size);
  for (int y = 0; y < image.rows; ++y) {
    filterRow(image, y, buffers.rows.data() + row_bytes * static_cast<std::size_t>(y));
  }

  static constexpr std::array<std::uint8_t, 8> kSignature = {0x89, 'P',  'N',  'G',
                                                             '\r', '\n', 0x1a, '\n'};
  std::array<std::uint8_t, 13> header{};
  put32(header.data(), static_cast<std::uint32_t>(image.cols));
  put32(header.data() + 4, static_cast<std::uint32_t>(image.rows));
  header[8] = image.depth() == CV_16U ? 16 : 8;  // bit depth
  header[9] = image.channels() == 3 ? 2 : 0;     // colour type: RGB or greyscale
  // header[10..12]: deflate compression, adaptive filtering, no interlace (all 0)

  const std::size_t bound = libdeflate_zlib_compress_bound(buffers.compressor.get(), raw_size);
  png.clear();
  detail::reserveGrowing(png, kSignature.size() + 25 + 12 + bound + 12);
  png.insert(png.end(), kSignature.begin(), kSignature.end());
  appendChunk(png, "IHDR", header.data(), header.size());
  // IDAT: compressed straight into the file buffer, after the chunk's length and type.
  const std::size_t idat = png.size();
  png.resize(idat + 8 + bound);
  const std::size_t compressed = libdeflate_zlib_compress(
      buffers.compressor.get(), buffers.rows.data(), raw_size, png.data() + idat + 8, bound);
  put32(png.data() + idat, static_cast<std::uint32_t>(compressed));
  std::memcpy(png.data() + idat + 4, "IDAT", 4);
  png.resize(idat + 8 + compressed + 4);
  put32(png.data() + idat + 8 + compressed,
        libdeflate_crc32(0, png.data() + idat + 4, compressed + 4));
  appendChunk(png, "IEND", nullptr, 0);
}

}  // namespace segcat::io
