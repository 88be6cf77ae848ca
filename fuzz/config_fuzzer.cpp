// The config JSON (src/pipeline/config.cpp): parsing, the strict key check, every stage's
// from_json and the parameter ranges (loadConfig, as `--config` does).
#include "fuzz_support.hpp"
#include "segcat/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  const auto path = fuzz::writeScratch("config.json", {reinterpret_cast<const char*>(data), size});
  fuzz::expectOnlySegcatErrors([&] { (void)loadConfig(path.string()); });
  return 0;
}
