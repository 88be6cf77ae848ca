// The template store JSON (src/objects/template_store.cpp): loadTemplateStore, as `detect`,
// `learn` and `templates` read it.
#include "fuzz_support.hpp"
#include "segcat/objects.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace segcat;
  const auto path =
      fuzz::writeScratch("templates.json", {reinterpret_cast<const char*>(data), size});
  fuzz::expectOnlySegcatErrors([&] { (void)loadTemplateStore(path.string()); });
  return 0;
}
