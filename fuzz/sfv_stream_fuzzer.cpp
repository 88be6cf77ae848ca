// The SFV stream (readSfvFrame, src/features/sfv_stream.cpp), as `track --sfv-stream` output is
// read back. Each input is read twice: as it is, and with every frame's CRC-32 recomputed, so
// that mutations get past the checksum into the record checks.
#include "fuzz_support.hpp"
#include "segcat/features.hpp"

#include <zlib.h>

#include <sstream>

namespace {

constexpr std::size_t kHeader = 21;  // magic 4, version 1, frame index 4, timestamp 8, count 4

std::uint32_t readU32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t{static_cast<unsigned char>(s[at + i])} << (8 * i);
  return v;
}

// The stream with each complete frame's trailing CRC-32 set to the frame's checksum.
std::string withFixedChecksums(std::string s) {
  std::size_t at = 0;
  while (at + kHeader <= s.size()) {
    const std::uint64_t count = readU32(s, at + 17);
    const std::uint64_t body = kHeader + count * segcat::kSfvRecordSize;
    if (count > segcat::kSfvStreamMaxCount || at + body + 4 > s.size()) break;
    const auto crc = static_cast<std::uint32_t>(
        crc32(0, reinterpret_cast<const Bytef*>(s.data() + at), static_cast<uInt>(body)));
    for (int i = 0; i < 4; ++i) s[at + body + i] = static_cast<char>(crc >> (8 * i));
    at += body + 4;
  }
  return s;
}

void readAll(const std::string& bytes) {
  segcat::fuzz::expectOnlySegcatErrors([&] {
    std::istringstream in(bytes);
    segcat::SfvFrame frame;
    while (segcat::readSfvFrame(in, frame, "fuzz.sfv")) {
    }
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  readAll(bytes);
  readAll(withFixedChecksums(bytes));
  return 0;
}
