#include "vvc/grid/npy.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

using core::InputError;

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicLen = 6;

bool HostIsLittleEndian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// A minimal parser of the header's Python dict literal, e.g.
// {'descr': '<f8', 'fortran_order': False, 'shape': (38496,), }
class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& source) : s_(text), source_(source) {}

  void Parse(std::string& descr, bool& fortran, std::vector<std::int64_t>& shape) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    Expect('{');
    for (;;) {
      Skip();
      if (Peek() == '}') break;
      const std::string key = String();
      Expect(':');
      Skip();
      if (key == "descr") {
        descr = String();
        have_descr = true;
      } else if (key == "fortran_order") {
        fortran = Bool();
        have_fortran = true;
      } else if (key == "shape") {
        shape = Tuple();
        have_shape = true;
      } else {
        Fail("unexpected header key '" + key + "'");
      }
      Skip();
      if (Peek() == ',') {
        ++pos_;
        continue;
      }
      Skip();
      if (Peek() != '}') Fail("expected ',' or '}' in the header");
    }
    if (!have_descr || !have_fortran || !have_shape) {
      Fail("header lacks one of 'descr', 'fortran_order', 'shape'");
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(source_ + ": not a valid .npy header: " + what);
  }
  void Skip() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  char Peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
  void Expect(char c) {
    Skip();
    if (Peek() != c) Fail(std::string("expected '") + c + "'");
    ++pos_;
  }
  std::string String() {
    Skip();
    const char quote = Peek();
    if (quote != '\'' && quote != '"') Fail("expected a quoted string");
    const size_t end = s_.find(quote, pos_ + 1);
    if (end == std::string_view::npos) Fail("unterminated string");
    std::string out(s_.substr(pos_ + 1, end - pos_ - 1));
    pos_ = end + 1;
    return out;
  }
  bool Bool() {
    if (s_.substr(pos_, 4) == "True") {
      pos_ += 4;
      return true;
    }
    if (s_.substr(pos_, 5) == "False") {
      pos_ += 5;
      return false;
    }
    Fail("expected True or False for 'fortran_order'");
  }
  std::vector<std::int64_t> Tuple() {
    Expect('(');
    std::vector<std::int64_t> dims;
    for (;;) {
      Skip();
      if (Peek() == ')') {
        ++pos_;
        return dims;
      }
      if (!std::isdigit(static_cast<unsigned char>(Peek()))) Fail("expected a dimension in 'shape'");
      std::int64_t value = 0;
      while (std::isdigit(static_cast<unsigned char>(Peek()))) {
        value = value * 10 + (s_[pos_++] - '0');
        if (value > (std::int64_t{1} << 40)) Fail("dimension too large in 'shape'");
      }
      dims.push_back(value);
      Skip();
      if (Peek() == ',') ++pos_;
    }
  }

  std::string_view s_;
  const std::string& source_;
  size_t pos_ = 0;
};

}  // namespace

NpyArray ParseNpy(std::string_view bytes, const std::string& source) {
  if (!HostIsLittleEndian()) throw InputError(source + ": .npy reading needs a little-endian host");
  if (bytes.size() < kMagicLen + 2 || bytes.substr(0, kMagicLen) != std::string_view(kMagic, kMagicLen)) {
    throw InputError(source + ": not a .npy file (bad magic string)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  const int minor = static_cast<unsigned char>(bytes[7]);
  size_t header_len = 0, header_start = 0;
  if (major == 1 && minor == 0) {
    if (bytes.size() < 10) throw InputError(source + ": truncated .npy header");
    header_len = static_cast<unsigned char>(bytes[8]) |
                 (static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    header_start = 10;
  } else if ((major == 2 || major == 3) && minor == 0) {
    if (bytes.size() < 12) throw InputError(source + ": truncated .npy header");
    header_len = 0;
    for (int i = 3; i >= 0; --i) header_len = (header_len << 8) | static_cast<unsigned char>(bytes[8 + i]);
    header_start = 12;
  } else {
    throw InputError(source + ": unsupported .npy format version " + std::to_string(major) + "." +
                     std::to_string(minor) + " (supported: 1.0, 2.0, 3.0)");
  }
  if (bytes.size() < header_start + header_len) throw InputError(source + ": truncated .npy header");
  std::string descr;
  bool fortran = false;
  std::vector<std::int64_t> shape;
  HeaderParser(bytes.substr(header_start, header_len), source).Parse(descr, fortran, shape);

  size_t item = 0;
  if (descr == "<f8") {
    item = 8;
  } else if (descr == "<f4") {
    item = 4;
  } else {
    throw InputError(source + ": unsupported .npy dtype '" + descr +
                     "' (supported: '<f8' float64, '<f4' float32, little-endian)");
  }
  if (shape.empty() || shape.size() > 2) {
    throw InputError(source + ": .npy array has " + std::to_string(shape.size()) +
                     " dimensions; a profile must be 1-D or 2-D");
  }
  if (fortran && shape.size() == 2) {
    throw InputError(source +
                     ": .npy array is in Fortran (column-major) order; save it in C order "
                     "(numpy.ascontiguousarray)");
  }
  // The element count, bounded by what the file can hold (no overflow).
  const size_t data_start = header_start + header_len;
  const std::uint64_t available = (bytes.size() - data_start) / item;
  std::int64_t count = 1;
  for (std::int64_t d : shape) {
    if (d != 0 && static_cast<std::uint64_t>(count) > available / static_cast<std::uint64_t>(d)) {
      throw InputError(source + ": .npy shape needs more values than the file's " +
                       std::to_string(bytes.size() - data_start) + " data bytes hold (truncated file)");
    }
    count *= d;
  }
  const size_t expected = static_cast<size_t>(count) * item;
  if (bytes.size() - data_start != expected) {
    throw InputError(source + ": .npy data section has " + std::to_string(bytes.size() - data_start) +
                     " bytes, shape and dtype need " + std::to_string(expected) +
                     (bytes.size() - data_start < expected ? " (truncated file)" : " (trailing bytes)"));
  }
  NpyArray out;
  out.shape = shape;
  out.data.resize(static_cast<size_t>(count));
  const char* p = bytes.data() + data_start;
  for (std::int64_t i = 0; i < count; ++i) {
    double v;
    if (item == 8) {
      std::memcpy(&v, p + i * 8, 8);
    } else {
      float f;
      std::memcpy(&f, p + i * 4, 4);
      v = f;
    }
    if (!std::isfinite(v)) {
      std::ostringstream where;
      if (shape.size() == 2) {
        where << "[" << i / shape[1] << ", " << i % shape[1] << "]";
      } else {
        where << "[" << i << "]";
      }
      throw InputError(source + ": non-finite value (" + std::string(std::isnan(v) ? "NaN" : "Inf") +
                       ") at " + where.str());
    }
    out.data[static_cast<size_t>(i)] = v;
  }
  return out;
}

NpyArray ReadNpy(const std::string& path) {
  return ParseNpy(core::ReadInputFile(path, core::kMaxProfileBytes, "profile (.npy)"), path);
}

std::string EncodeNpy(const NpyArray& array) {
  if (array.shape.empty() || array.shape.size() > 2)
    throw InputError("EncodeNpy: shape must have 1 or 2 dims");
  std::int64_t count = 1;
  for (std::int64_t d : array.shape) count *= d;
  if (count != static_cast<std::int64_t>(array.data.size())) {
    throw InputError("EncodeNpy: shape holds " + std::to_string(count) + " values, data has " +
                     std::to_string(array.data.size()));
  }
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (";
  header += std::to_string(array.shape[0]);
  header += array.shape.size() == 1 ? ",), }" : ", " + std::to_string(array.shape[1]) + "), }";
  // Pad with spaces so that the data starts at a multiple of 64 bytes.
  const size_t unpadded = kMagicLen + 4 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::string out(kMagic, kMagicLen);
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>((header.size() >> 8) & 0xff);
  out += header;
  const size_t data_start = out.size();
  out.resize(data_start + array.data.size() * 8);
  if (!array.data.empty()) std::memcpy(&out[data_start], array.data.data(), array.data.size() * 8);
  return out;
}

void WriteNpy(const std::string& path, const NpyArray& array) {
  core::WriteFileAtomically(path, EncodeNpy(array));
}

}  // namespace vvc::grid
