// Little-endian binary records for checkpoints (length-prefixed fields; the
// reader throws core::InputError on a short or inconsistent record).
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/core/error.h"

namespace vvc::apps {

class BinaryWriter {
 public:
  void U64(std::uint64_t v) { Raw(&v, sizeof(v)); }
  void I64(std::int64_t v) { Raw(&v, sizeof(v)); }
  void F64(double v) { Raw(&v, sizeof(v)); }
  void Bytes(std::string_view s) {
    U64(s.size());
    out_.append(s.data(), s.size());
  }
  template <typename T>
  void Vector(const std::vector<T>& v) {
    U64(v.size());
    if (!v.empty()) Raw(v.data(), v.size() * sizeof(T));
  }
  const std::string& str() const { return out_; }

 private:
  void Raw(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::string out_;
};

class BinaryReader {
 public:
  BinaryReader(std::string_view data, std::string source) : data_(data), source_(std::move(source)) {}
  std::uint64_t U64() { return Pod<std::uint64_t>(); }
  std::int64_t I64() { return Pod<std::int64_t>(); }
  double F64() { return Pod<double>(); }
  std::string Bytes() {
    const std::uint64_t n = U64();
    Need(n);
    std::string s(data_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  template <typename T>
  std::vector<T> Vector() {
    const std::uint64_t n = U64();
    if (n > data_.size()) Corrupt();
    Need(n * sizeof(T));
    std::vector<T> v(n);
    if (n) std::memcpy(v.data(), data_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return v;
  }
  bool AtEnd() const { return pos_ == data_.size(); }

 private:
  template <typename T>
  T Pod() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  void Need(std::uint64_t n) {
    if (n > data_.size() - pos_) Corrupt();
  }
  [[noreturn]] void Corrupt() const { throw core::InputError(source_ + ": truncated or corrupt record"); }

  std::string_view data_;
  size_t pos_ = 0;
  std::string source_;
};

}  // namespace vvc::apps
