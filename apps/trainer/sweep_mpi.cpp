#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include "sweep_mpi.h"

#include <mpi.h>

#include <chrono>
#include <cstdlib>
#include <sstream>
#include <thread>
#include <vector>

// Every call goes through MPI's profiling names (PMPI_*): Debian's sequential
// MUMPS (libdmumps_seq, linked through Ipopt) exports stub MPI_Init,
// MPI_Comm_rank and MPI_Finalize that shadow Open MPI's in the trainer
// binary; nothing defines PMPI_* but Open MPI.
namespace vvc::apps {
namespace {

constexpr int kTagUpdate = 1;
constexpr int kTagFinished = 2;
constexpr int kTagBytes = 3;
constexpr char kSep = '\x1f';

std::string Encode(int trial, const TrialState& s) {
  std::ostringstream out;
  out.precision(17);
  out << trial << kSep << static_cast<int>(s.status) << kSep << s.resume << kSep << s.exit_code << kSep
      << s.attempts << kSep << s.wall_seconds << kSep << s.rank << kSep << s.message;
  return out.str();
}

void Decode(const std::string& text, int* trial, TrialState* s) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : text) {
    if (c == kSep && f.size() < 7) {
      f.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  f.push_back(cur);
  if (f.size() != 8) std::abort();  // our own encoding: cannot happen
  *trial = std::stoi(f[0]);
  s->status = static_cast<TrialStatus>(std::stoi(f[1]));
  s->resume = f[2] == "1";
  s->exit_code = std::stoi(f[3]);
  s->attempts = std::stoi(f[4]);
  s->wall_seconds = std::stod(f[5]);
  s->rank = std::stoi(f[6]);
  s->message = f[7];
}

void Wait(MPI_Request* request) {
  int done = 0;
  PMPI_Test(request, &done, MPI_STATUS_IGNORE);
  while (!done) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    PMPI_Test(request, &done, MPI_STATUS_IGNORE);
  }
}

}  // namespace

bool Cluster::LaunchedUnderMpi() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") || std::getenv("PMI_RANK");
}

Cluster::Cluster() {
  if (!LaunchedUnderMpi()) return;
  PMPI_Init(nullptr, nullptr);
  mpi_ = true;
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Cluster::~Cluster() {
  if (!mpi_) return;
  Barrier();
  PMPI_Finalize();
}

void Cluster::SendUpdate(int trial, const TrialState& state) {
  if (!mpi_ || rank_ == 0) return;
  const std::string msg = Encode(trial, state);
  MPI_Request request;
  PMPI_Issend(msg.data(), static_cast<int>(msg.size()), MPI_CHAR, 0, kTagUpdate, MPI_COMM_WORLD, &request);
  Wait(&request);
}

void Cluster::SendFinished() {
  if (!mpi_ || rank_ == 0) return;
  char nothing = 0;
  MPI_Request request;
  PMPI_Issend(&nothing, 1, MPI_CHAR, 0, kTagFinished, MPI_COMM_WORLD, &request);
  Wait(&request);
}

bool Cluster::PollMessage(int* trial, TrialState* state) {
  if (!mpi_) return false;
  int flag = 0;
  MPI_Status status;
  PMPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
  if (!flag) return false;
  int count = 0;
  PMPI_Get_count(&status, MPI_CHAR, &count);
  std::string buf(static_cast<size_t>(count), '\0');
  PMPI_Recv(buf.data(), count, MPI_CHAR, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD,
            MPI_STATUS_IGNORE);
  if (status.MPI_TAG == kTagFinished) {
    *trial = -1;
  } else {
    Decode(buf, trial, state);
  }
  return true;
}

void Cluster::Barrier() {
  if (!mpi_) return;
  MPI_Request request;
  PMPI_Ibarrier(MPI_COMM_WORLD, &request);
  Wait(&request);
}

bool Cluster::Broadcast(bool value) {
  if (!mpi_) return value;
  char byte = value ? 1 : 0;
  MPI_Request request;
  PMPI_Ibcast(&byte, 1, MPI_CHAR, 0, MPI_COMM_WORLD, &request);
  Wait(&request);
  return byte != 0;
}

void Cluster::SendBytes(int to, const std::string& bytes) {
  if (!mpi_) return;
  MPI_Request request;
  PMPI_Issend(bytes.data(), static_cast<int>(bytes.size()), MPI_CHAR, to, kTagBytes, MPI_COMM_WORLD,
              &request);
  Wait(&request);
}

std::string Cluster::ReceiveBytes(int from) {
  if (!mpi_) return {};
  int flag = 0;
  MPI_Status status;
  for (;;) {
    PMPI_Iprobe(from, kTagBytes, MPI_COMM_WORLD, &flag, &status);
    if (flag) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  int count = 0;
  PMPI_Get_count(&status, MPI_CHAR, &count);
  std::string buf(static_cast<size_t>(count), '\0');
  PMPI_Recv(buf.data(), count, MPI_CHAR, from, kTagBytes, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return buf;
}

void Cluster::Abort(int exit_code) {
  if (mpi_) PMPI_Abort(MPI_COMM_WORLD, exit_code);
  std::exit(exit_code);
}

}  // namespace vvc::apps
