// An independent reader of TensorBoard event files, for the tests: a bitwise
// CRC32C and a protobuf wire-format parser written here, not the writer's
// table or the generated code. Include it from one translation unit per
// test binary.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace vvc::test::tb {

// ---------------------------------------------------------------------------
// The independent reader.

// CRC-32C one bit at a time (RFC 3720), no table.
std::uint32_t BitwiseCrc32c(const std::string& data) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (const char ch : data) {
    c ^= static_cast<unsigned char>(ch);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
  }
  return ~c;
}

std::uint32_t Masked(std::uint32_t crc) {
  const std::uint32_t rotated = (crc >> 15) | (crc << 17);
  return static_cast<std::uint32_t>(rotated + 0xa282ead8u);
}

std::uint64_t LittleEndian(const std::string& s, size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s[at + i])) << (8 * i);
  return v;
}

struct ScalarValue {
  std::string tag;
  bool has_value = false;  // field 2 present
  float value = 0.0f;
};

struct Event {
  double wall_time = 0.0;
  std::int64_t step = 0;
  bool has_file_version = false;
  std::string file_version;
  std::vector<ScalarValue> values;
};

// Protobuf wire format: a message as (field number, wire type, payload).
class Wire {
 public:
  explicit Wire(std::string bytes) : s_(std::move(bytes)) {}
  bool Done() const { return at_ >= s_.size(); }
  std::uint64_t Varint() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (at_ >= s_.size()) throw std::runtime_error("varint past the end");
      const auto b = static_cast<unsigned char>(s_[at_++]);
      v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    throw std::runtime_error("varint too long");
  }
  std::string Bytes(size_t n) {
    if (n > s_.size() - at_) throw std::runtime_error("field past the end");
    std::string out = s_.substr(at_, n);
    at_ += n;
    return out;
  }

 private:
  std::string s_;
  size_t at_ = 0;
};

ScalarValue ParseValue(const std::string& bytes) {
  ScalarValue v;
  Wire w(bytes);
  while (!w.Done()) {
    const std::uint64_t key = w.Varint();
    if (key == (1 << 3 | 2)) {
      v.tag = w.Bytes(w.Varint());
    } else if (key == (2 << 3 | 5)) {
      const std::string raw = w.Bytes(4);
      const auto bits = static_cast<std::uint32_t>(LittleEndian(raw, 0, 4));
      std::memcpy(&v.value, &bits, 4);
      v.has_value = true;
    } else {
      throw std::runtime_error("Summary.Value: unexpected key " + std::to_string(key));
    }
  }
  return v;
}

Event ParseEvent(const std::string& bytes) {
  Event e;
  Wire w(bytes);
  while (!w.Done()) {
    const std::uint64_t key = w.Varint();
    if (key == (1 << 3 | 1)) {
      const std::uint64_t bits = LittleEndian(w.Bytes(8), 0, 8);
      std::memcpy(&e.wall_time, &bits, 8);
    } else if (key == (2 << 3 | 0)) {
      e.step = static_cast<std::int64_t>(w.Varint());
    } else if (key == (3 << 3 | 2)) {
      e.file_version = w.Bytes(w.Varint());
      e.has_file_version = true;
    } else if (key == (5 << 3 | 2)) {
      Wire summary(w.Bytes(w.Varint()));
      while (!summary.Done()) {
        if (summary.Varint() != (1 << 3 | 2)) throw std::runtime_error("Summary: unexpected key");
        e.values.push_back(ParseValue(summary.Bytes(summary.Varint())));
      }
    } else {
      throw std::runtime_error("Event: unexpected key " + std::to_string(key));
    }
  }
  return e;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every record of an event file; a failed expectation for each bad CRC or
// framing error.
std::vector<Event> ReadEventFile(const std::string& path) {
  const std::string s = ReadAll(path);
  std::vector<Event> events;
  size_t at = 0;
  while (at < s.size()) {
    if (s.size() - at < 16) {
      ADD_FAILURE() << path << ": " << s.size() - at << " stray bytes at offset " << at;
      break;
    }
    const std::uint64_t length = LittleEndian(s, at, 8);
    EXPECT_EQ(LittleEndian(s, at + 8, 4), Masked(BitwiseCrc32c(s.substr(at, 8))))
        << path << ": length CRC at offset " << at;
    if (length > s.size() - at - 16) {
      ADD_FAILURE() << path << ": record at offset " << at << " runs past the end";
      break;
    }
    const std::string data = s.substr(at + 12, length);
    EXPECT_EQ(LittleEndian(s, at + 12 + length, 4), Masked(BitwiseCrc32c(data)))
        << path << ": data CRC at offset " << at;
    events.push_back(ParseEvent(data));
    at += 16 + length;
  }
  return events;
}

std::vector<std::string> EventFiles(const std::string& run_dir) {
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(run_dir + "/tb")) files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

std::string TempDir(const std::string& name) {
  const std::string dir = "/tmp/vvc_tensorboard_test_" + std::to_string(getpid()) + "_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace vvc::test::tb
