// Intrinsics files (src/io/intrinsics.cpp): `fx fy cx cy [w h]` or a 3x3 matrix as text, or an
// Open3D PinholeCameraIntrinsic JSON. The first byte picks .txt (even) or .json (odd); the
// intrinsics read are then scaled to two image sizes, as a source does.
#include "fuzz_support.hpp"
#include "io/detail.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  if (size == 0) return 0;
  const std::string name = (data[0] & 1) != 0 ? "k/intrinsics.json" : "k/intrinsics.txt";
  const auto path = fuzz::writeScratch(name, {reinterpret_cast<const char*>(data) + 1, size - 1});
  fuzz::expectOnlySegcatErrors([&] {
    const io::IntrinsicsSpec k = io::readIntrinsicsFile(path);
    (void)k.forImage(640, 480);
    (void)k.forImage(1, 1);
  });
  return 0;
}
