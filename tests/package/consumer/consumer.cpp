// The consumer of the installed segcat package: `consumer RECORDING` reads the recording's first
// frame and segments it; prints "segcat VERSION: WxH, N segments" and fails on an empty result.
#include <segcat/io.hpp>
#include <segcat/segmentation.hpp>
#include <segcat/version.hpp>

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: consumer RECORDING\n";
    return 2;
  }
  try {
    segcat::SourceOptions options;
    options.count = 1;
    auto source = segcat::openSource(argv[1], options);
    segcat::RgbdFrame frame;
    if (!source->next(frame)) {
      std::cerr << "consumer: no frame in " << argv[1] << "\n";
      return 1;
    }
    segcat::Segmenter segmenter;
    segcat::Segmentation segmentation;
    segmenter.segment(frame, segmentation);
    std::cout << "segcat " << segcat::kVersion << ": " << frame.color.cols << "x"
              << frame.color.rows << ", " << segmentation.count() << " segments\n";
    return segmentation.count() > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "consumer: " << e.what() << "\n";
    return 1;
  }
}
