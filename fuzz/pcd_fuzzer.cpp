// The PCD reader (src/io/pcd.cpp): our header precheck, PCL's header and body parsers and the
// conversion of the organized cloud into a frame. The file sits alone in its folder, so no
// intrinsics file is found and the intrinsics are estimated from the XYZ, as for a real cloud.
#include "fuzz_support.hpp"
#include "io/detail.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  const auto path =
      fuzz::writeScratch("pcd/cloud.pcd", {reinterpret_cast<const char*>(data), size});
  fuzz::expectOnlySegcatErrors([&] {
    auto source = io::openPcd(path, SourceOptions{});
    RgbdFrame frame;
    while (source->next(frame)) {
    }
  });
  return 0;
}
