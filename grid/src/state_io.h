// Plain little-endian byte records for the checkpoint state of grid objects
// (Environment, RolloutPool). Private to the grid library.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/core/error.h"

namespace vvc::grid::detail {

class StateWriter {
 public:
  template <typename T>
  void Pod(const T& v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void Doubles(const double* p, std::int64_t n) {
    Pod(n);
    out_.append(reinterpret_cast<const char*>(p), static_cast<size_t>(n) * sizeof(double));
  }
  void Doubles(const std::vector<double>& v) { Doubles(v.data(), static_cast<std::int64_t>(v.size())); }
  void Doubles(const Eigen::VectorXd& v) { Doubles(v.data(), v.size()); }
  void Bytes(const std::string& s) {
    Pod(static_cast<std::int64_t>(s.size()));
    out_ += s;
  }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

class StateReader {
 public:
  StateReader(std::string_view data, const char* what) : data_(data), what_(what) {}
  template <typename T>
  T Pod() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::vector<double> Doubles() {
    const auto n = Pod<std::int64_t>();
    if (n < 0) Fail();
    Need(static_cast<size_t>(n) * sizeof(double));
    std::vector<double> v(static_cast<size_t>(n));
    std::memcpy(v.data(), data_.data() + pos_, v.size() * sizeof(double));
    pos_ += v.size() * sizeof(double);
    return v;
  }
  Eigen::VectorXd Vector() {
    const std::vector<double> v = Doubles();
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }
  std::string Bytes() {
    const auto n = Pod<std::int64_t>();
    if (n < 0) Fail();
    Need(static_cast<size_t>(n));
    std::string s(data_.substr(pos_, static_cast<size_t>(n)));
    pos_ += static_cast<size_t>(n);
    return s;
  }
  void ExpectEnd() const {
    if (pos_ != data_.size()) Fail();
  }
  [[noreturn]] void Fail() const {
    throw core::InputError(std::string(what_) + ": saved state is truncated or does not fit this object");
  }

 private:
  void Need(size_t n) const {
    if (n > data_.size() - pos_) Fail();
  }
  std::string_view data_;
  size_t pos_ = 0;
  const char* what_;
};

}  // namespace vvc::grid::detail
