#include "vvc/core/binary_record.h"

#include <cstring>

#include "vvc/core/error.h"

namespace vvc::core {

void RecordWriter::PutLe(std::uint64_t v, int width) {
  for (int i = 0; i < width; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

void RecordWriter::F32(float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  U32(bits);
}

void RecordWriter::F64(double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  U64(bits);
}

void RecordWriter::Bytes(std::string_view s) {
  U64(s.size());
  out_.append(s.data(), s.size());
}

std::size_t RecordWriter::BeginBytes() {
  const std::size_t at = out_.size();
  U64(0);
  return at;
}

void RecordWriter::EndBytes(std::size_t at) {
  const std::uint64_t n = out_.size() - at - 8;
  for (int i = 0; i < 8; ++i) out_[at + i] = static_cast<char>((n >> (8 * i)) & 0xffu);
}

RecordReader::RecordReader(std::string_view bytes, std::string what) : data_(bytes), what_(std::move(what)) {}

void RecordReader::Need(std::uint64_t n) const {
  if (n > data_.size() - pos_) Fail();
}

std::uint64_t RecordReader::GetLe(int width) {
  Need(static_cast<std::uint64_t>(width));
  std::uint64_t v = 0;
  for (int i = 0; i < width; ++i) {
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(data_[pos_ + i])) << (8 * i);
  }
  pos_ += static_cast<std::size_t>(width);
  return v;
}

const char* RecordReader::RawBytes(std::size_t n) {
  Need(n);
  const char* p = data_.data() + pos_;
  pos_ += n;
  return p;
}

std::uint8_t RecordReader::U8() { return static_cast<std::uint8_t>(GetLe(1)); }

bool RecordReader::Bool() {
  const std::uint8_t v = U8();
  if (v > 1) Fail("a boolean that is neither 0 nor 1");
  return v == 1;
}

float RecordReader::F32() {
  const std::uint32_t bits = U32();
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

double RecordReader::F64() {
  const std::uint64_t bits = U64();
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

std::string RecordReader::Bytes() { return std::string(BytesView()); }

std::string_view RecordReader::BytesView() {
  const std::uint64_t n = U64();
  Need(n);
  const std::string_view s = data_.substr(pos_, static_cast<std::size_t>(n));
  pos_ += static_cast<std::size_t>(n);
  return s;
}

void RecordReader::ExpectEnd() const {
  if (!AtEnd()) Fail(std::to_string(remaining()) + " trailing bytes");
}

void RecordReader::Fail(const std::string& reason) const {
  throw InputError(what_ + ": truncated or corrupt record" + (reason.empty() ? "" : " (" + reason + ")"));
}

}  // namespace vvc::core
