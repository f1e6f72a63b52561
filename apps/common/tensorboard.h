// TensorBoard event files: scalars as TensorFlow Event records, framed as
// TFRecords, written without TensorFlow (docs/RUN_DIRECTORY.md, `tb/`).
//
// A TFRecord is: uint64 length (little-endian), uint32 masked CRC32C of those
// 8 bytes, the data, uint32 masked CRC32C of the data; masked(crc) =
// ((crc >> 15) | (crc << 17)) + 0xa282ead8. The data is one serialised Event
// (proto/tensorboard_event.proto).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/core/append_file.h"

namespace vvc::apps {

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78, initial value and
// final xor 0xFFFFFFFF): Crc32c("123456789") = 0xE3069283.
std::uint32_t Crc32c(std::string_view data);
// TFRecord's masking of a CRC32C (stored CRCs of CRC-bearing data stay sound).
std::uint32_t MaskCrc(std::uint32_t crc);
// One TFRecord around `data`.
std::string TfRecord(std::string_view data);

// Seconds since the Unix epoch (an Event's wall_time).
double UnixSeconds();

// Appends scalar events to a new event file of `<run_dir>/tb/`. Records are
// buffered in memory and reach the file on Flush() (or past 64 KiB); a
// crash may leave a partial last record, which TensorBoard's reader drops.
// Errors: core::IoError naming the path. Not thread-safe.
class TensorBoardWriter {
 public:
  // Creates `<run_dir>/tb/` if needed (never through a link) and a new file
  // in it, `events.out.tfevents.<unix seconds>.<hostname>` (with `.<n>`
  // appended if that name is taken), whose first record is the Event with
  // file_version "brain.Event:2". `claim`, when given, is called with the
  // file's path relative to run_dir ("tb/events...") before it is created,
  // and returns the path to write (the run directory's manifest,
  // owned_directory.h).
  using Claim = std::function<std::string(const std::string& relative)>;
  explicit TensorBoardWriter(const std::string& run_dir, const Claim& claim = nullptr);

  // A scalar Event: Summary{Value{tag, simple_value = float(value)}}.
  void Add(const std::string& tag, std::int64_t step, double value, double wall_time);
  void Flush() { file_.Flush(); }
  const std::string& path() const { return file_.path(); }

 private:
  core::AppendFile file_;
};

// Rewrites the event files of `<run_dir>/tb/` (atomically, each that
// changes) without the scalar events for which `keep(tag, step)` is false,
// and without damaged bytes (a torn last record of a crash; a record whose
// CRC or length does not fit): reading goes on at the next record that
// checks out, so one flipped byte loses one record, not the rest of the
// file. Returns one line per file repaired, for the log. A resume calls it with the
// checkpoint's counts, so that steps recorded after the last checkpoint of a
// session that died are not there twice. Removes leftovers of rewrites cut
// short (`<file>.tmp.<pid>`): the caller holds the run directory. Only the
// files for which `owns(<path relative to run_dir>)` is true are touched (all
// when it is null). No `tb/`: nothing to do. IoError on a file that cannot be
// read or rewritten.
std::vector<std::string> DropEvents(
    const std::string& run_dir, const std::function<bool(const std::string& tag, std::int64_t step)>& keep,
    const std::function<bool(const std::string& relative)>& owns = nullptr);

}  // namespace vvc::apps
