// The reference actions of a scenario and their cache file format.
//
// Cache file, little-endian binary (core::RecordWriter fields, no vector
// count prefixes):
//   "VVCREFC1", u32 format version (1), u32 0, u64 key, u64 steps,
//   u64 devices, u64 failed steps, f64 q_mvar[steps * devices],
//   u8 status[steps] (OpfStatus), u64 FNV-1a 64 checksum of everything before it.
// Only this pair of functions reads and writes it; reference_cache.h decides
// where the files live and when they are valid.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/opf/options.h"

namespace vvc::opf {

struct ReferenceActions {
  int num_steps = 0;
  int num_devices = 0;
  std::vector<double> q_mvar;     // [t * num_devices + d], fallbacks applied
  std::vector<OpfStatus> status;  // per step, as the solver reported
  int failed_steps = 0;           // steps whose status is not kOptimal
  std::uint64_t key = 0;
  bool loaded_from_disk = false;
  std::string cache_note;  // how LoadOrComputeReferenceActions got it (for logs)

  double Q(int t, int d) const { return q_mvar[static_cast<size_t>(t) * num_devices + d]; }
};

// The file format above (num_steps, num_devices, key, q_mvar, status and
// failed_steps of `actions`; loaded_from_disk and cache_note are not stored).
std::string SerializeReferenceActions(const ReferenceActions& actions);

// Returns false (and why, in *reason: "too short", "magic", "version", "key",
// "dimensions", "size ... (truncated or padded)", "checksum", "status",
// "failed-step count") if `bytes` is not a whole, intact cache of
// `expected_key` with these dimensions; *out is untouched then.
bool ParseReferenceActions(std::string_view bytes, std::uint64_t expected_key, int num_steps, int num_devices,
                           ReferenceActions* out, std::string* reason);

}  // namespace vvc::opf
