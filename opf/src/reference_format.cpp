#include "vvc/opf/reference_format.h"

#include <utility>

#include "reference_internal.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"

namespace vvc::opf {
namespace {

constexpr char kMagic[] = "VVCREFC1";  // 8 bytes on disk, without the NUL
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8 * 4;
constexpr std::size_t kChecksumBytes = 8;

}  // namespace

std::string SerializeReferenceActions(const ReferenceActions& a) {
  core::RecordWriter w;
  for (int i = 0; i < 8; ++i) w.U8(static_cast<std::uint8_t>(kMagic[i]));
  w.U32(internal::kFormatVersion);
  w.U32(0);
  w.U64(a.key);
  w.U64(static_cast<std::uint64_t>(a.num_steps));
  w.U64(static_cast<std::uint64_t>(a.num_devices));
  w.U64(static_cast<std::uint64_t>(a.failed_steps));
  for (double q : a.q_mvar) w.F64(q);
  for (OpfStatus s : a.status) w.U8(static_cast<std::uint8_t>(s));
  const std::uint64_t sum = internal::Fnv1a(w.bytes());
  w.U64(sum);
  return w.Take();
}

bool ParseReferenceActions(std::string_view bytes, std::uint64_t expected_key, int num_steps, int num_devices,
                           ReferenceActions* out, std::string* reason) {
  auto fail = [reason](const std::string& why) {
    if (reason != nullptr) *reason = why;
    return false;
  };
  if (bytes.size() < kHeaderBytes + kChecksumBytes) {
    return fail("file too short (" + std::to_string(bytes.size()) + " bytes)");
  }
  try {
    core::RecordReader r(bytes, "reference-action cache");
    for (int i = 0; i < 8; ++i) {
      if (r.U8() != static_cast<std::uint8_t>(kMagic[i]))
        return fail("not a reference-action cache (bad magic)");
    }
    const std::uint32_t version = r.U32();
    r.U32();  // reserved
    const std::uint64_t key = r.U64();
    const std::uint64_t steps = r.U64();
    const std::uint64_t devices = r.U64();
    const std::uint64_t failed = r.U64();
    if (version != internal::kFormatVersion) {
      return fail("format version " + std::to_string(version) + " is not supported");
    }
    if (key != expected_key) return fail("key mismatch");
    if (steps != static_cast<std::uint64_t>(num_steps) ||
        devices != static_cast<std::uint64_t>(num_devices)) {
      return fail("dimensions " + std::to_string(steps) + "x" + std::to_string(devices) + " instead of " +
                  std::to_string(num_steps) + "x" + std::to_string(num_devices));
    }
    const std::size_t expected_size = kHeaderBytes + steps * devices * 8 + steps + kChecksumBytes;
    if (bytes.size() != expected_size) {
      return fail("size " + std::to_string(bytes.size()) + " bytes instead of " +
                  std::to_string(expected_size) + " (truncated or padded)");
    }
    const std::string_view body = bytes.substr(0, bytes.size() - kChecksumBytes);
    core::RecordReader tail(bytes.substr(body.size()), "reference-action cache checksum");
    if (tail.U64() != internal::Fnv1a(body)) return fail("checksum mismatch (corrupted)");

    ReferenceActions a;
    a.num_steps = num_steps;
    a.num_devices = num_devices;
    a.key = key;
    a.q_mvar.resize(steps * devices);
    a.status.resize(steps);
    for (double& q : a.q_mvar) q = r.F64();
    int counted = 0;
    for (OpfStatus& s : a.status) {
      const std::uint8_t v = r.U8();
      if (v > static_cast<std::uint8_t>(OpfStatus::kFailed)) return fail("invalid step status");
      s = static_cast<OpfStatus>(v);
      counted += s == OpfStatus::kOptimal ? 0 : 1;
    }
    if (static_cast<std::uint64_t>(counted) != failed) {
      return fail("failed-step count does not match the statuses");
    }
    a.failed_steps = counted;
    *out = std::move(a);
    return true;
  } catch (const core::InputError& e) {
    return fail(e.what());  // the size check above leaves the reader nothing to find
  }
}

}  // namespace vvc::opf
