// A fixed-capacity replay buffer of transitions (obs, action, reward,
// next_obs, done) in structure-of-arrays form, written by several threads and
// sampled uniformly without locks.
//
// Layout: one array per field, row-major by slot ([slot * dim + j]), values
// stored as float (an inserted double is rounded to the nearest float). The
// buffer is a ring: the k-th insert (its ticket, counted from 0) goes to slot
// k % capacity and replaces the transition of ticket k - capacity.
//
// Concurrency protocol (a seqlock per slot): Insert claims a ticket with one
// atomic fetch_add, marks its slot "being written" (odd sequence number),
// writes the fields, then publishes the slot (even sequence number, release).
// Sample reads a slot's sequence number (acquire), the fields, then the
// sequence number again, and re-reads the same slot until both agree and are
// even. Fields are relaxed atomics, so the protocol is data-race free in the
// C++ memory model (and clean under ThreadSanitizer).
//
// Guaranteed:
//  - Any number of threads may Insert concurrently, and any number may Sample
//    concurrently with them (each sampler with its own Rng).
//  - A sampled row is exactly one inserted transition: all five fields come
//    from the same Insert, never from two (no torn reads). The row's ticket is
//    reported, so callers can tell which insert it was.
//  - A sampled transition's Insert had completed (published) when it was read.
//  - Each row's slot is drawn uniformly from [0, n), n = min(inserts claimed,
//    capacity) read at the start of the Sample call, independently per row
//    (with replacement). A slot claimed but not yet published is waited for
//    (a bounded wait: a write is a few hundred stores); a slot being
//    overwritten yields the newer transition.
//  - Inserts from one thread get increasing tickets; with one inserting thread
//    the content is a deterministic function of the inserted sequence, and
//    Sample with a given Rng state on a quiescent buffer is deterministic.
// Not guaranteed:
//  - A batch is not a snapshot: rows may come from different moments, and
//    inserts completing during a Sample may or may not be seen.
//  - The order of tickets among concurrent writers is the order of their
//    fetch_add, i.e. thread timing.
//  - size() and inserted() are exact only when no Insert is in flight.
//  - Export/Import require quiescence (no concurrent Insert or Sample).
// Progress: Insert is wait-free except when it laps a writer still writing
// the same slot `capacity` tickets earlier (it then yields until that write is
// published); Sample retries a slot only while it is being written.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/core/rng.h"

namespace vvc::core {

class RecordWriter;  // core/binary_record.h

struct ReplayBufferOptions {
  std::int64_t capacity = 30000;
  int obs_dim = 0;
  int action_dim = 0;
  // A sixth field, the transition's cost (constrained learning: a
  // Lagrangian learner re-weighs it at each sample). Off: the buffer and its
  // state are the five fields alone.
  bool cost = false;

  // Throws InputError naming the bad field.
  void Validate() const;
};

// One transition to insert; pointers to obs_dim / action_dim / obs_dim values.
struct TransitionIn {
  const double* obs = nullptr;
  const double* action = nullptr;
  double reward = 0.0;
  const double* next_obs = nullptr;
  bool done = false;
  double cost = 0.0;  // kept only by a buffer with options.cost
};

// Caller-owned output arrays for a batch of B rows, row-major ([row * dim + j]).
// obs, action and reward are required; next_obs and done may be null
// together (not read: a single-period learner needs neither, and they are
// half of a row's bytes); tickets is optional.
struct BatchOut {
  float* obs = nullptr;              // B * obs_dim
  float* action = nullptr;           // B * action_dim
  float* reward = nullptr;           // B
  float* next_obs = nullptr;         // B * obs_dim, or null (with done)
  float* done = nullptr;             // B, 1.0f or 0.0f, or null (with next_obs)
  std::uint64_t* tickets = nullptr;  // B, the insert number of each row
  float* cost = nullptr;             // B; with options.cost, optional (ignored without)
};

class ReplayBuffer {
 public:
  explicit ReplayBuffer(const ReplayBufferOptions& options);
  ReplayBuffer(const ReplayBuffer&) = delete;
  ReplayBuffer& operator=(const ReplayBuffer&) = delete;

  // Inserts one transition; returns its ticket.
  std::uint64_t Insert(const TransitionIn& t);

  // Inserting a batch in an order fixed in advance, from several threads:
  // Claim(n) returns the first of n consecutive tickets, and InsertClaimed
  // writes one of them. Every claimed ticket must be inserted exactly once,
  // and soon: a sampler that draws a claimed slot waits for it. Insert(t) is
  // InsertClaimed(Claim(1), t).
  std::uint64_t Claim(int n);
  void InsertClaimed(std::uint64_t ticket, const TransitionIn& t);

  // Fills `batch` rows sampled uniformly (see above). Returns false (and
  // writes nothing) when the buffer is empty.
  bool Sample(int batch, Rng& rng, const BatchOut& out) const;

  // Reads the transition of `ticket` into row 0 of `out`; false if it was
  // never inserted, is not yet published, or has been overwritten.
  bool Read(std::uint64_t ticket, const BatchOut& out) const;

  std::int64_t capacity() const { return options_.capacity; }
  int obs_dim() const { return options_.obs_dim; }
  int action_dim() const { return options_.action_dim; }
  bool has_cost() const { return options_.cost; }
  // Number of tickets claimed so far.
  std::uint64_t inserted() const { return next_ticket_.load(std::memory_order_acquire); }
  // min(inserted(), capacity()).
  std::int64_t size() const;

  // Whole-buffer state for checkpoints, slot by slot. Quiescent use only.
  struct Snapshot {
    std::int64_t capacity = 0;
    int obs_dim = 0, action_dim = 0;
    std::uint64_t next_ticket = 0;
    std::vector<std::uint64_t> sequence;  // per slot: 0 empty, 2 (g + 1) holds generation g
    std::vector<float> obs, action, reward, next_obs, done;
    std::vector<float> cost;  // empty without options.cost
  };
  Snapshot Export() const;
  // Replaces the content; throws InputError if the dimensions differ or the
  // snapshot is inconsistent.
  void Import(const Snapshot& snapshot);
  // The snapshot as bytes (core/binary_record.h) and back, for checkpoints.
  // LoadState throws InputError on a record that does not fit this buffer.
  std::string SaveState() const;
  void LoadState(std::string_view bytes);
  // SaveState()'s bytes appended to `w`, straight from the slots: a
  // checkpoint then holds the buffer's bytes once (its writer), not in
  // three copies (snapshot, state, checkpoint). StateBytes() is their size.
  void SaveState(RecordWriter& w) const;
  std::size_t StateBytes() const;

 private:
  // Copies slot `slot` into row `row` of `out` once its sequence is stable and
  // even; returns that sequence number.
  std::uint64_t ReadSlot(std::int64_t slot, int row, const BatchOut& out) const;
  // Asks the CPU for the cache lines ReadSlot will read (next: next_obs and done too).
  void Prefetch(std::int64_t slot, bool next) const;

  ReplayBufferOptions options_;
  std::atomic<std::uint64_t> next_ticket_{0};
  std::unique_ptr<std::atomic<std::uint64_t>[]> sequence_;
  std::unique_ptr<std::atomic<float>[]> obs_, action_, reward_, next_obs_, done_;
  std::unique_ptr<std::atomic<float>[]> cost_;  // null without options.cost
};

}  // namespace vvc::core
