// Image decoding and writing without OpenCV's imgcodecs in the process: PNG and JPEG, which every
// reader and writer of segcat uses, are decoded here with libpng and libjpeg-turbo exactly as
// cv::imdecode decodes them; every other format (TIFF, PNM, BMP, EXR, ...) and every case this code
// does not take on (palettes, transparency, grey with alpha, CMYK, EXIF orientation) goes through
// OpenCV in the OpenCV extras module (src/core/module.hpp).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace segcat::io {

// Decodes `bytes` as cv::imdecode(bytes, flags) does, for flags cv::IMREAD_COLOR (8-bit BGR) and
// cv::IMREAD_UNCHANGED (other flags: OpenCV). Throws Error(where, reason) when the data cannot be
// decoded.
void decodeImage(const std::vector<unsigned char>& bytes, int flags, cv::Mat& image,
                 const std::string& where);

}  // namespace segcat::io
