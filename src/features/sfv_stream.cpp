// The 47-byte SFV record and the framed SFV stream (see features.hpp for the layout).
#include "segcat/core.hpp"
#include "segcat/features.hpp"

#include <zlib.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <istream>
#include <ostream>

namespace segcat {
namespace {

constexpr char kMagic[4] = {'S', 'F', 'V', 'S'};
constexpr std::size_t kHeaderSize = 4 + 1 + 4 + 8 + 4;

void putU32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t getU32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
void putU64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint64_t getU64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
void putF32(std::uint8_t*& p, float f) {
  putU32(p, std::bit_cast<std::uint32_t>(f));
  p += 4;
}
float getF32(const std::uint8_t*& p) {
  const float f = std::bit_cast<float>(getU32(p));
  p += 4;
  return f;
}

std::uint32_t crc(std::uint32_t running, const std::uint8_t* data, std::size_t size) {
  return static_cast<std::uint32_t>(crc32(running, data, static_cast<uInt>(size)));
}

// Why a deserialized record cannot be an SFV, or "" when it can.
std::string recordProblem(const SegmentFeatureVector& f) {
  const float scalars[] = {f.length, f.width, f.area, f.flatness, f.elongation};
  for (float s : scalars) {
    if (!std::isfinite(s) || s < 0) return "a shape feature is negative or not finite";
  }
  if (f.flatness > 0.34f || f.elongation > 1.0f) return "flatness or elongation out of range";
  if (!f.normal.allFinite() || !f.centroid.allFinite()) return "normal or centroid not finite";
  const float n = f.normal.norm();
  if (n != 0.0f && std::abs(n - 1.0f) > 1e-3f) return "normal is not a unit vector";
  return "";
}

}  // namespace

SfvRecord serialize(const SegmentFeatureVector& f) {
  SfvRecord record{};
  std::uint8_t* p = record.data();
  putF32(p, f.length);
  putF32(p, f.width);
  putF32(p, f.area);
  putF32(p, f.flatness);
  putF32(p, f.elongation);
  *p++ = f.hue;
  *p++ = f.sat;
  *p++ = f.val;
  for (int i = 0; i < 3; ++i) putF32(p, f.normal[i]);
  for (int i = 0; i < 3; ++i) putF32(p, f.centroid[i]);
  return record;
}

SegmentFeatureVector deserialize(const SfvRecord& record) {
  SegmentFeatureVector f;
  const std::uint8_t* p = record.data();
  f.length = getF32(p);
  f.width = getF32(p);
  f.area = getF32(p);
  f.flatness = getF32(p);
  f.elongation = getF32(p);
  f.hue = *p++;
  f.sat = *p++;
  f.val = *p++;
  for (int i = 0; i < 3; ++i) f.normal[i] = getF32(p);
  for (int i = 0; i < 3; ++i) f.centroid[i] = getF32(p);
  return f;
}

void writeSfvFrame(std::ostream& out, std::uint32_t frame_index, double timestamp,
                   std::span<const SegmentFeatureVector> sfvs) {
  if (sfvs.size() > kSfvStreamMaxCount) {
    throw Error("SFV stream", "frame holds " + std::to_string(sfvs.size()) +
                                  " segments, more than the format's limit");
  }
  std::uint8_t header[kHeaderSize];
  std::memcpy(header, kMagic, 4);
  header[4] = kSfvStreamVersion;
  putU32(header + 5, frame_index);
  putU64(header + 9, std::bit_cast<std::uint64_t>(timestamp));
  putU32(header + 17, static_cast<std::uint32_t>(sfvs.size()));
  std::uint32_t check = crc(0, header, kHeaderSize);
  out.write(reinterpret_cast<const char*>(header), kHeaderSize);
  for (const SegmentFeatureVector& f : sfvs) {
    const SfvRecord record = serialize(f);
    check = crc(check, record.data(), record.size());
    out.write(reinterpret_cast<const char*>(record.data()), record.size());
  }
  std::uint8_t tail[4];
  putU32(tail, check);
  out.write(reinterpret_cast<const char*>(tail), 4);
  if (!out) throw Error("SFV stream", "write failed");
}

bool readSfvFrame(std::istream& in, SfvFrame& frame, const std::string& stream_name) {
  std::uint8_t header[kHeaderSize];
  in.read(reinterpret_cast<char*>(header), kHeaderSize);
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got == 0) return false;
  if (got < 4 || std::memcmp(header, kMagic, 4) != 0) {
    throw Error(stream_name, "not an SFV stream frame (bad magic)");
  }
  if (got < kHeaderSize) throw Error(stream_name, "truncated frame header");
  if (header[4] != kSfvStreamVersion) {
    throw Error(stream_name, "unsupported SFV stream version " + std::to_string(header[4]) +
                                 " (this build reads " + std::to_string(kSfvStreamVersion) + ")");
  }
  frame.frame_index = getU32(header + 5);
  frame.timestamp = std::bit_cast<double>(getU64(header + 9));
  const std::uint32_t count = getU32(header + 17);
  const std::string where = "frame " + std::to_string(frame.frame_index);
  if (count > kSfvStreamMaxCount) {
    throw Error(stream_name, where + ": segment count " + std::to_string(count) +
                                 " is beyond the format's limit (corrupt header)");
  }
  std::uint32_t check = crc(0, header, kHeaderSize);
  frame.sfvs.resize(count);
  SfvRecord record;
  for (std::uint32_t i = 0; i < count; ++i) {
    in.read(reinterpret_cast<char*>(record.data()), record.size());
    if (static_cast<std::size_t>(in.gcount()) != record.size()) {
      throw Error(stream_name, where + ": truncated after " + std::to_string(i) + " of " +
                                   std::to_string(count) + " records");
    }
    check = crc(check, record.data(), record.size());
    frame.sfvs[i] = deserialize(record);
  }
  std::uint8_t tail[4];
  in.read(reinterpret_cast<char*>(tail), 4);
  if (in.gcount() != 4) throw Error(stream_name, where + ": truncated before the checksum");
  if (getU32(tail) != check) throw Error(stream_name, where + ": checksum mismatch (corrupt data)");
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string problem = recordProblem(frame.sfvs[i]);
    if (!problem.empty()) {
      throw Error(stream_name, where + ", record " + std::to_string(i) + ": " + problem);
    }
  }
  return true;
}

}  // namespace segcat
