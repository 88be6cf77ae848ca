#include "io/image_codec.hpp"

#include <cstdio>  // before jpeglib.h, which uses FILE

#include <jpeglib.h>
#include <png.h>

#include <opencv2/imgcodecs.hpp>

#include <bit>
#include <csetjmp>
#include <cstring>
#include <string>
#include <vector>

#include "core/module.hpp"
#include "opencv_extras/opencv_extras_api.hpp"
#include "segcat/core.hpp"

namespace segcat::io {

namespace {

// ---- PNG (libpng) ------------------------------------------------------------------------------
// libpng reports errors by longjmp: the functions holding a jmp_buf own no C++ object with a
// destructor (the image rows belong to the caller).

struct PngReader {
  const unsigned char* data = nullptr;
  std::size_t size = 0;
  std::size_t offset = 0;
  png_structp png = nullptr;
  png_infop info = nullptr;
  char error[200] = {};
};

void pngRead(png_structp png, png_bytep out, png_size_t count) {
  auto* r = static_cast<PngReader*>(png_get_io_ptr(png));
  if (count > r->size - r->offset) png_error(png, "unexpected end of data");
  std::memcpy(out, r->data + r->offset, count);
  r->offset += count;
}

void pngError(png_structp png, png_const_charp message) {
  auto* r = static_cast<PngReader*>(png_get_error_ptr(png));
  std::snprintf(r->error, sizeof r->error, "%s", message);
  png_longjmp(png, 1);
}

void pngWarning(png_structp, png_const_charp) {}

// The header, and the transformations to cv::imdecode's layout; false with r.error on a libpng
// error. `type` is the OpenCV type of the result, or -1 for a PNG left to OpenCV.
bool pngHeader(PngReader& r, int flags, int& width, int& height, int& type) {
  if (setjmp(png_jmpbuf(r.png))) return false;
  png_set_read_fn(r.png, &r, pngRead);
  png_read_info(r.png, r.info);
  png_uint_32 w = 0, h = 0;
  int depth = 0, color = 0, interlace = 0;
  png_get_IHDR(r.png, r.info, &w, &h, &depth, &color, &interlace, nullptr, nullptr);
  width = static_cast<int>(w);
  height = static_cast<int>(h);
  type = -1;
  const bool plain = (depth == 8 || depth == 16) && interlace == PNG_INTERLACE_NONE &&
                     !png_get_valid(r.png, r.info, PNG_INFO_tRNS) &&
                     (color == PNG_COLOR_TYPE_GRAY || color == PNG_COLOR_TYPE_RGB ||
                      color == PNG_COLOR_TYPE_RGB_ALPHA);
  if (!plain) return true;
  const bool colour = color != PNG_COLOR_TYPE_GRAY;
  if (flags == cv::IMREAD_COLOR) {
    if (depth == 16) png_set_strip_16(r.png);
    if (color == PNG_COLOR_TYPE_RGB_ALPHA) png_set_strip_alpha(r.png);
    if (colour)
      png_set_bgr(r.png);
    else
      png_set_gray_to_rgb(r.png);
    type = CV_8UC3;
  } else {
    // PNG stores 16-bit samples big-endian.
    if (depth == 16 && std::endian::native == std::endian::little) png_set_swap(r.png);
    if (colour) png_set_bgr(r.png);
    const int channels = color == PNG_COLOR_TYPE_GRAY ? 1 : color == PNG_COLOR_TYPE_RGB ? 3 : 4;
    type = CV_MAKETYPE(depth == 16 ? CV_16U : CV_8U, channels);
  }
  png_read_update_info(r.png, r.info);
  return true;
}

bool pngRows(PngReader& r, png_bytep* rows) {
  if (setjmp(png_jmpbuf(r.png))) return false;
  png_read_image(r.png, rows);
  png_read_end(r.png, nullptr);
  return true;
}

// False when the PNG is one for OpenCV.
bool decodePng(const unsigned char* data, std::size_t size, int flags, cv::Mat& image,
               const std::string& where) {
  PngReader r;
  r.data = data;
  r.size = size;
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r, pngError, pngWarning);
  if (!r.png) throw Error(where, "out of memory");
  r.info = png_create_info_struct(r.png);
  struct Release {
    PngReader& r;
    ~Release() { png_destroy_read_struct(&r.png, r.info ? &r.info : nullptr, nullptr); }
  } release{r};
  if (!r.info) throw Error(where, "out of memory");
  int width = 0, height = 0, type = -1;
  if (!pngHeader(r, flags, width, height, type)) {
    throw Error(where, std::string("cannot decode image: ") + r.error);
  }
  if (type < 0) return false;
  image.create(height, width, type);
  thread_local std::vector<png_bytep> rows;  // the reader threads decode a frame each
  rows.resize(static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) rows[static_cast<std::size_t>(y)] = image.ptr<png_byte>(y);
  if (!pngRows(r, rows.data())) {
    throw Error(where, std::string("cannot decode image: ") + r.error);
  }
  return true;
}

// ---- JPEG (libjpeg-turbo) ----------------------------------------------------------------------

struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {};
};

void jpegError(j_common_ptr info) {
  auto* e = reinterpret_cast<JpegError*>(info->err);
  info->err->format_message(info, e->message);
  std::longjmp(e->jump, 1);
}

void jpegSilence(j_common_ptr, int) {}

// Whether libjpeg saw an APP1 "Exif" marker (jpeg_save_markers before the header).
bool hasExif(const jpeg_decompress_struct& info) {
  for (jpeg_saved_marker_ptr m = info.marker_list; m != nullptr; m = m->next) {
    if (m->marker == JPEG_APP0 + 1 && m->data_length >= 4 && std::memcmp(m->data, "Exif", 4) == 0) {
      return true;
    }
  }
  return false;
}

bool jpegHeader(jpeg_decompress_struct& info, JpegError& error, const unsigned char* data,
                std::size_t size, int flags, int& type) {
  if (setjmp(error.jump)) return false;
  jpeg_create_decompress(&info);
  jpeg_mem_src(&info, data, static_cast<unsigned long>(size));
  jpeg_save_markers(&info, JPEG_APP0 + 1, 16);  // enough of APP1 to see "Exif"
  jpeg_read_header(&info, TRUE);
  type = -1;
  // CMYK, and Exif (whose orientation cv::imdecode applies): OpenCV decodes them.
  if (info.num_components == 4 || hasExif(info)) return true;
  if (flags == cv::IMREAD_COLOR || info.num_components != 1) {
    info.out_color_space = JCS_EXT_BGR;
    type = CV_8UC3;
  } else {
    info.out_color_space = JCS_GRAYSCALE;
    type = CV_8UC1;
  }
  jpeg_start_decompress(&info);
  return true;
}

bool jpegRows(jpeg_decompress_struct& info, JpegError& error, cv::Mat& image) {
  if (setjmp(error.jump)) return false;
  while (info.output_scanline < info.output_height) {
    JSAMPROW row = image.ptr<JSAMPLE>(static_cast<int>(info.output_scanline));
    jpeg_read_scanlines(&info, &row, 1);
  }
  jpeg_finish_decompress(&info);
  return true;
}

bool decodeJpeg(const unsigned char* data, std::size_t size, int flags, cv::Mat& image,
                const std::string& where) {
  jpeg_decompress_struct info{};
  JpegError error{};
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = jpegError;
  error.manager.emit_message = jpegSilence;
  struct Release {
    jpeg_decompress_struct& info;
    ~Release() { jpeg_destroy_decompress(&info); }
  } release{info};
  int type = -1;
  if (!jpegHeader(info, error, data, size, flags, type)) {
    throw Error(where, std::string("cannot decode image: ") + error.message);
  }
  if (type < 0) return false;
  image.create(static_cast<int>(info.output_height), static_cast<int>(info.output_width), type);
  if (!jpegRows(info, error, image)) {
    throw Error(where, std::string("cannot decode image: ") + error.message);
  }
  return true;
}

}  // namespace

void decodeImage(const std::vector<unsigned char>& bytes, int flags, cv::Mat& image,
                 const std::string& where) {
  const unsigned char* b = bytes.data();
  const std::size_t size = bytes.size();
  if (flags == cv::IMREAD_COLOR || flags == cv::IMREAD_UNCHANGED) {
    if (size >= 8 && png_sig_cmp(b, 0, 8) == 0 && decodePng(b, size, flags, image, where)) return;
    if (size >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF &&
        decodeJpeg(b, size, flags, image, where)) {
      return;
    }
  }
  std::string error;
  if (!detail::opencvExtras().decode(bytes, flags, image, error)) {
    throw Error(where, error.empty() ? "cannot decode image (corrupt or not an image)"
                                     : "cannot decode image: " + error);
  }
}

}  // namespace segcat::io
