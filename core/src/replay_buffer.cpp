#include "vvc/core/replay_buffer.h"

#include <algorithm>
#include <string>
#include <thread>

#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"

namespace vvc::core {
namespace {

static_assert(std::atomic<float>::is_always_lock_free, "the replay buffer needs lock-free float atomics");
static_assert(std::atomic<std::uint64_t>::is_always_lock_free,
              "the replay buffer needs lock-free 64-bit atomics");

std::unique_ptr<std::atomic<float>[]> Zeros(std::int64_t n) {
  return std::unique_ptr<std::atomic<float>[]>(new std::atomic<float>[static_cast<size_t>(n)]());
}

constexpr auto kRelaxed = std::memory_order_relaxed;

}  // namespace

void ReplayBufferOptions::Validate() const {
  if (capacity < 1 || capacity > (std::int64_t{1} << 32)) {
    throw InputError("replay buffer capacity must be in [1, 2^32], got " + std::to_string(capacity));
  }
  if (obs_dim < 1) throw InputError("replay buffer obs_dim must be >= 1, got " + std::to_string(obs_dim));
  if (action_dim < 1)
    throw InputError("replay buffer action_dim must be >= 1, got " + std::to_string(action_dim));
}

ReplayBuffer::ReplayBuffer(const ReplayBufferOptions& options) : options_(options) {
  options_.Validate();
  const std::int64_t c = options_.capacity;
  sequence_.reset(new std::atomic<std::uint64_t>[static_cast<size_t>(c)]());
  obs_ = Zeros(c * options_.obs_dim);
  action_ = Zeros(c * options_.action_dim);
  reward_ = Zeros(c);
  next_obs_ = Zeros(c * options_.obs_dim);
  done_ = Zeros(c);
  if (options_.cost) cost_ = Zeros(c);
}

std::int64_t ReplayBuffer::size() const {
  const std::uint64_t n = inserted();
  return n < static_cast<std::uint64_t>(options_.capacity) ? static_cast<std::int64_t>(n) : options_.capacity;
}

std::uint64_t ReplayBuffer::Insert(const TransitionIn& t) {
  const std::uint64_t ticket = Claim(1);
  InsertClaimed(ticket, t);
  return ticket;
}

std::uint64_t ReplayBuffer::Claim(int n) {
  if (n < 1) throw InputError("replay buffer: Claim needs n >= 1, got " + std::to_string(n));
  return next_ticket_.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_acq_rel);
}

void ReplayBuffer::InsertClaimed(std::uint64_t ticket, const TransitionIn& t) {
  if (ticket >= next_ticket_.load(std::memory_order_relaxed)) {
    throw InputError("replay buffer: ticket " + std::to_string(ticket) + " was not claimed");
  }
  const std::uint64_t cap = static_cast<std::uint64_t>(options_.capacity);
  const std::int64_t slot = static_cast<std::int64_t>(ticket % cap);
  const std::uint64_t generation = ticket / cap;
  std::atomic<std::uint64_t>& seq = sequence_[slot];
  // The previous occupant (ticket - capacity) must be published first.
  while (seq.load(std::memory_order_acquire) != 2 * generation) std::this_thread::yield();
  seq.store(2 * generation + 1, kRelaxed);
  std::atomic_thread_fence(std::memory_order_release);
  const int od = options_.obs_dim, ad = options_.action_dim;
  std::atomic<float>* o = &obs_[slot * od];
  std::atomic<float>* no = &next_obs_[slot * od];
  std::atomic<float>* a = &action_[slot * ad];
  for (int j = 0; j < od; ++j) o[j].store(static_cast<float>(t.obs[j]), kRelaxed);
  for (int j = 0; j < ad; ++j) a[j].store(static_cast<float>(t.action[j]), kRelaxed);
  reward_[slot].store(static_cast<float>(t.reward), kRelaxed);
  for (int j = 0; j < od; ++j) no[j].store(static_cast<float>(t.next_obs[j]), kRelaxed);
  done_[slot].store(t.done ? 1.0f : 0.0f, kRelaxed);
  if (cost_) cost_[slot].store(static_cast<float>(t.cost), kRelaxed);
  seq.store(2 * generation + 2, std::memory_order_release);
}

std::uint64_t ReplayBuffer::ReadSlot(std::int64_t slot, int row, const BatchOut& out) const {
  const int od = options_.obs_dim, ad = options_.action_dim;
  const std::atomic<float>* o = &obs_[slot * od];
  const std::atomic<float>* no = &next_obs_[slot * od];
  const std::atomic<float>* a = &action_[slot * ad];
  float* oo = out.obs + static_cast<std::int64_t>(row) * od;
  float* ono = out.next_obs != nullptr ? out.next_obs + static_cast<std::int64_t>(row) * od : nullptr;
  float* oa = out.action + static_cast<std::int64_t>(row) * ad;
  const std::atomic<std::uint64_t>& seq = sequence_[slot];
  for (;;) {
    const std::uint64_t before = seq.load(std::memory_order_acquire);
    if (before == 0 || (before & 1) != 0) {  // not yet published, or being written
      std::this_thread::yield();
      continue;
    }
    for (int j = 0; j < od; ++j) oo[j] = o[j].load(kRelaxed);
    for (int j = 0; j < ad; ++j) oa[j] = a[j].load(kRelaxed);
    out.reward[row] = reward_[slot].load(kRelaxed);
    if (out.next_obs != nullptr) {
      for (int j = 0; j < od; ++j) ono[j] = no[j].load(kRelaxed);
      out.done[row] = done_[slot].load(kRelaxed);
    }
    if (cost_ && out.cost != nullptr) out.cost[row] = cost_[slot].load(kRelaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq.load(kRelaxed) == before) return before;
  }
}

void ReplayBuffer::Prefetch(std::int64_t slot, bool next) const {
  // Every cache line of the slot's fields: its rows are scattered over
  // arrays far larger than the caches, and a batch's slots are random.
  auto lines = [](const void* from, std::size_t bytes) {
    const char* p = static_cast<const char*>(from);
    for (std::size_t b = 0; b < bytes; b += 64) __builtin_prefetch(p + b);
    __builtin_prefetch(p + bytes - 1);
  };
  const std::size_t od = static_cast<std::size_t>(options_.obs_dim);
  const std::size_t ad = static_cast<std::size_t>(options_.action_dim);
  lines(&sequence_[slot], sizeof(std::uint64_t));
  lines(&obs_[slot * options_.obs_dim], od * sizeof(float));
  lines(&action_[slot * options_.action_dim], ad * sizeof(float));
  lines(&reward_[slot], sizeof(float));
  if (next) {
    lines(&next_obs_[slot * options_.obs_dim], od * sizeof(float));
    lines(&done_[slot], sizeof(float));
  }
}

bool ReplayBuffer::Sample(int batch, Rng& rng, const BatchOut& out) const {
  const std::int64_t n = size();
  if (n == 0) return false;
  const std::uint64_t cap = static_cast<std::uint64_t>(options_.capacity);
  // The slots are drawn in row order, kAhead rows before they are read, and
  // their lines prefetched meanwhile: the same rows, read with the memory
  // latency of kAhead rows overlapped.
  constexpr int kAhead = 4;
  std::int64_t ahead[kAhead];
  auto draw = [&](int row) {
    const std::int64_t slot = static_cast<std::int64_t>(rng.UniformInt(static_cast<std::uint64_t>(n)));
    ahead[row % kAhead] = slot;
    Prefetch(slot, out.next_obs != nullptr);
  };
  for (int row = 0; row < std::min(batch, kAhead); ++row) draw(row);
  for (int row = 0; row < batch; ++row) {
    const std::int64_t slot = ahead[row % kAhead];
    if (row + kAhead < batch) draw(row + kAhead);
    const std::uint64_t seq = ReadSlot(slot, row, out);
    if (out.tickets != nullptr) out.tickets[row] = (seq / 2 - 1) * cap + static_cast<std::uint64_t>(slot);
  }
  return true;
}

bool ReplayBuffer::Read(std::uint64_t ticket, const BatchOut& out) const {
  const std::uint64_t cap = static_cast<std::uint64_t>(options_.capacity);
  const std::int64_t slot = static_cast<std::int64_t>(ticket % cap);
  const std::uint64_t want = 2 * (ticket / cap) + 2;
  const std::uint64_t now = sequence_[slot].load(std::memory_order_acquire);
  if (now != want) return false;  // not published yet, being rewritten, or overwritten
  const std::uint64_t got = ReadSlot(slot, 0, out);
  if (got != want) return false;
  if (out.tickets != nullptr) out.tickets[0] = ticket;
  return true;
}

ReplayBuffer::Snapshot ReplayBuffer::Export() const {
  Snapshot s;
  const std::int64_t c = options_.capacity;
  s.capacity = c;
  s.obs_dim = options_.obs_dim;
  s.action_dim = options_.action_dim;
  s.next_ticket = next_ticket_.load(std::memory_order_acquire);
  s.sequence.resize(c);
  for (std::int64_t i = 0; i < c; ++i) s.sequence[i] = sequence_[i].load(std::memory_order_acquire);
  auto copy = [](const std::unique_ptr<std::atomic<float>[]>& from, std::int64_t count,
                 std::vector<float>& to) {
    to.resize(count);
    for (std::int64_t i = 0; i < count; ++i) to[i] = from[i].load(kRelaxed);
  };
  copy(obs_, c * options_.obs_dim, s.obs);
  copy(action_, c * options_.action_dim, s.action);
  copy(reward_, c, s.reward);
  copy(next_obs_, c * options_.obs_dim, s.next_obs);
  copy(done_, c, s.done);
  if (cost_) copy(cost_, c, s.cost);
  return s;
}

void ReplayBuffer::Import(const Snapshot& s) {
  const std::int64_t c = options_.capacity;
  const int od = options_.obs_dim, ad = options_.action_dim;
  if (s.capacity != c || s.obs_dim != od || s.action_dim != ad) {
    throw InputError("replay buffer snapshot has capacity/obs_dim/action_dim " + std::to_string(s.capacity) +
                     "/" + std::to_string(s.obs_dim) + "/" + std::to_string(s.action_dim) + ", buffer has " +
                     std::to_string(c) + "/" + std::to_string(od) + "/" + std::to_string(ad));
  }
  if (static_cast<std::int64_t>(s.sequence.size()) != c ||
      static_cast<std::int64_t>(s.obs.size()) != c * od ||
      static_cast<std::int64_t>(s.action.size()) != c * ad ||
      static_cast<std::int64_t>(s.reward.size()) != c ||
      static_cast<std::int64_t>(s.next_obs.size()) != c * od ||
      static_cast<std::int64_t>(s.done.size()) != c ||
      static_cast<std::int64_t>(s.cost.size()) != (options_.cost ? c : 0)) {
    throw InputError(
        "replay buffer snapshot arrays have the wrong sizes (or a cost field where the buffer "
        "has none, or none where it has one)");
  }
  const std::uint64_t cap = static_cast<std::uint64_t>(c);
  for (std::int64_t i = 0; i < c; ++i) {
    // The slot of ticket k holds generation k / cap; the latest ticket of slot
    // i below next_ticket fixes the expected sequence number.
    const std::uint64_t slot = static_cast<std::uint64_t>(i);
    const std::uint64_t expected = s.next_ticket > slot ? 2 * ((s.next_ticket - 1 - slot) / cap) + 2 : 0;
    if (s.sequence[i] != expected) {
      throw InputError("replay buffer snapshot slot " + std::to_string(i) + " has sequence " +
                       std::to_string(s.sequence[i]) + ", expected " + std::to_string(expected));
    }
  }
  next_ticket_.store(s.next_ticket, std::memory_order_release);
  for (std::int64_t i = 0; i < c; ++i) sequence_[i].store(s.sequence[i], std::memory_order_release);
  auto copy = [](const std::vector<float>& from, std::unique_ptr<std::atomic<float>[]>& to) {
    for (size_t i = 0; i < from.size(); ++i) to[i].store(from[i], kRelaxed);
  };
  copy(s.obs, obs_);
  copy(s.action, action_);
  copy(s.reward, reward_);
  copy(s.next_obs, next_obs_);
  copy(s.done, done_);
  if (cost_) copy(s.cost, cost_);
  std::atomic_thread_fence(std::memory_order_release);
}

std::string ReplayBuffer::SaveState() const {
  RecordWriter w;
  w.Reserve(StateBytes());
  SaveState(w);
  return w.Take();
}

std::size_t ReplayBuffer::StateBytes() const {
  const std::size_t c = static_cast<std::size_t>(options_.capacity);
  const std::size_t per_slot = 2 * static_cast<std::size_t>(options_.obs_dim) + options_.action_dim + 2;
  const std::size_t floats = c * (per_slot + (options_.cost ? 1 : 0));
  return 8 + 4 + 4 + 8 + (8 + 8 * c) + (options_.cost ? 6 : 5) * 8 + 4 * floats;
}

// The layout of Export's snapshot written field by field (what
// w.Vector(snapshot.x) writes), each array copied out of its atomics in parts.
void ReplayBuffer::SaveState(RecordWriter& w) const {
  constexpr std::size_t kPart = 1 << 16;
  const std::int64_t c = options_.capacity;
  w.I64(c);
  w.I32(options_.obs_dim);
  w.I32(options_.action_dim);
  w.U64(next_ticket_.load(std::memory_order_acquire));
  std::vector<std::uint64_t> words;
  w.U64(static_cast<std::uint64_t>(c));
  for (std::int64_t i = 0; i < c; i += kPart) {
    const std::int64_t n = std::min<std::int64_t>(kPart, c - i);
    words.resize(static_cast<std::size_t>(n));
    for (std::int64_t k = 0; k < n; ++k) words[k] = sequence_[i + k].load(std::memory_order_acquire);
    w.Elements(words.data(), words.size());
  }
  std::vector<float> part;
  auto write = [&](const std::unique_ptr<std::atomic<float>[]>& from, std::int64_t count) {
    w.U64(static_cast<std::uint64_t>(count));
    for (std::int64_t i = 0; i < count; i += kPart) {
      const std::int64_t n = std::min<std::int64_t>(kPart, count - i);
      part.resize(static_cast<std::size_t>(n));
      for (std::int64_t k = 0; k < n; ++k) part[k] = from[i + k].load(kRelaxed);
      w.Elements(part.data(), part.size());
    }
  };
  write(obs_, c * options_.obs_dim);
  write(action_, c * options_.action_dim);
  write(reward_, c);
  write(next_obs_, c * options_.obs_dim);
  write(done_, c);
  if (cost_) write(cost_, c);  // only then: a buffer without costs saves what it always did
}

void ReplayBuffer::LoadState(std::string_view bytes) {
  RecordReader r(bytes, "replay buffer state");
  Snapshot snap;
  snap.capacity = r.I64();
  snap.obs_dim = r.I32();
  snap.action_dim = r.I32();
  snap.next_ticket = r.U64();
  snap.sequence = r.Vector<std::uint64_t>();
  for (std::vector<float>* v : {&snap.obs, &snap.action, &snap.reward, &snap.next_obs, &snap.done}) {
    *v = r.Vector<float>();
  }
  if (options_.cost) snap.cost = r.Vector<float>();
  r.ExpectEnd();
  Import(snap);
}

}  // namespace vvc::core
