#include "tensorboard.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <system_error>
#include <vector>

#include "proto/tensorboard_event.pb.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;

constexpr std::uint32_t kCrc32cPolynomial = 0x82F63B78u;  // reflected Castagnoli
constexpr std::uint32_t kCrcMaskDelta = 0xa282ead8u;

std::array<std::uint32_t, 256> Crc32cTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ kCrc32cPolynomial : c >> 1;
    table[i] = c;
  }
  return table;
}

void PutLittleEndian(std::string& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

std::string HostName() {
  char name[256] = "";
  if (::gethostname(name, sizeof(name) - 1) != 0 || name[0] == '\0') return "localhost";
  return name;
}

// A file name in `dir` that no file has yet (a resume within the same second).
std::string NewEventFileName(const std::string& dir) {
  const std::string base = "events.out.tfevents." + std::to_string(std::time(nullptr)) + "." + HostName();
  std::string name = base;
  std::error_code ec;
  for (int n = 1; fs::exists(fs::symlink_status(dir + "/" + name, ec)); ++n)
    name = base + "." + std::to_string(n);
  return name;
}

std::uint64_t GetLittleEndian(std::string_view bytes, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[i]);
  return v;
}

}  // namespace

std::uint32_t Crc32c(std::string_view data) {
  static const std::array<std::uint32_t, 256> table = Crc32cTable();
  std::uint32_t c = 0xFFFFFFFFu;
  for (const char ch : data) c = table[(c ^ static_cast<unsigned char>(ch)) & 0xffu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::uint32_t MaskCrc(std::uint32_t crc) { return ((crc >> 15) | (crc << 17)) + kCrcMaskDelta; }

std::string TfRecord(std::string_view data) {
  std::string out;
  out.reserve(data.size() + 16);
  PutLittleEndian(out, data.size(), 8);
  PutLittleEndian(out, MaskCrc(Crc32c(out)), 4);
  out.append(data);
  PutLittleEndian(out, MaskCrc(Crc32c(data)), 4);
  return out;
}

double UnixSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

TensorBoardWriter::TensorBoardWriter(const std::string& run_dir, const Claim& claim) {
  const std::string dir = run_dir + "/tb";
  core::RequireRealDirectory(dir, /*may_be_missing=*/true);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw core::IoError("cannot create the TensorBoard directory " + dir + ": " +
                        (ec ? ec.message() : "not a directory"));
  }
  const std::string relative = "tb/" + NewEventFileName(dir);
  file_ = core::AppendFile(claim ? claim(relative) : run_dir + "/" + relative);
  tb::Event event;
  event.set_wall_time(UnixSeconds());
  event.set_file_version("brain.Event:2");
  file_.Append(TfRecord(event.SerializeAsString()));
}

void TensorBoardWriter::Add(const std::string& tag, std::int64_t step, double value, double wall_time) {
  tb::Event event;
  event.set_wall_time(wall_time);
  event.set_step(step);
  tb::Summary::Value* v = event.mutable_summary()->add_value();
  v->set_tag(tag);
  v->set_simple_value(static_cast<float>(value));
  file_.Append(TfRecord(event.SerializeAsString()));
}

namespace {

// The whole record at `at` if it checks out (both CRCs, a parseable Event):
// its length in bytes; 0 otherwise.
std::size_t RecordAt(std::string_view all, std::size_t at, tb::Event* event) {
  if (all.size() - at < 16) return 0;
  const std::string_view header = all.substr(at, 8);
  if (MaskCrc(Crc32c(header)) != GetLittleEndian(all.substr(at + 8, 4), 4)) return 0;
  const std::uint64_t length = GetLittleEndian(header, 8);
  if (length > all.size() - at - 16) return 0;
  const std::string_view data = all.substr(at + 12, length);
  if (MaskCrc(Crc32c(data)) != GetLittleEndian(all.substr(at + 12 + length, 4), 4)) return 0;
  if (!event->ParseFromArray(data.data(), static_cast<int>(data.size()))) return 0;
  return 16 + length;
}

}  // namespace

std::vector<std::string> DropEvents(
    const std::string& run_dir, const std::function<bool(const std::string& tag, std::int64_t step)>& keep,
    const std::function<bool(const std::string& relative)>& owns) {
  const std::string dir = run_dir + "/tb";
  core::RequireRealDirectory(dir, /*may_be_missing=*/true);
  if (!fs::is_directory(dir)) return {};
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("events.out.tfevents.", 0) != 0 || entry.symlink_status().type() != fs::file_type::regular)
      continue;
    const size_t tmp = name.find(".tmp.");
    const std::string relative = "tb/" + name.substr(0, tmp);
    if (owns && !owns(relative)) continue;
    if (tmp != std::string::npos) {
      fs::remove(entry.path());  // a rewrite cut short (the caller holds the run directory)
    } else {
      files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  std::vector<std::string> repairs;
  for (const std::string& path : files) {
    const std::string bytes = core::ReadFile(path);
    const std::string_view all(bytes);
    std::string kept;
    std::size_t at = 0, damaged_bytes = 0;
    int damaged_runs = 0;
    while (at < all.size()) {
      tb::Event event;
      const std::size_t length = RecordAt(all, at, &event);
      if (length == 0) {
        // Damaged bytes (a flipped byte, a torn last record): the next record
        // that checks out is where the file goes on; none is its end.
        std::size_t next = at + 1;
        tb::Event probe;
        while (next < all.size() && RecordAt(all, next, &probe) == 0) ++next;
        damaged_bytes += next - at;
        ++damaged_runs;
        at = next;
        continue;
      }
      bool wanted = true;
      for (const tb::Summary::Value& v : event.summary().value())
        wanted = wanted && keep(v.tag(), event.step());
      if (wanted) kept.append(all.substr(at, length));
      at += length;
    }
    if (damaged_bytes > 0) {
      repairs.push_back(path + ": " + std::to_string(damaged_bytes) + " damaged byte(s) in " +
                        std::to_string(damaged_runs) + " place(s) dropped (a torn last record, or records " +
                        "whose checksum failed); every record that checks out was kept");
    }
    if (kept.size() != bytes.size()) core::WriteFileAtomically(path, kept);
  }
  return repairs;
}

}  // namespace vvc::apps
