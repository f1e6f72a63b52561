// The trainer's view of an Open MPI job: which rank this process is, the
// messages by which the other ranks tell rank 0 about their sweep trials, and
// the byte transfers of a distributed cache build (build_cache.h).
//
// Every wait is a non-blocking request polled with 100 ms sleeps, never MPI's
// busy wait, so a rank that has finished its share does not steal a core from
// the trials still running. Not thread-safe (one driver thread per rank).
#pragma once

#include <string>

#include "sweep_index.h"

namespace vvc::apps {

class Cluster {
 public:
  // True when this process was started by an MPI launcher (mpirun or srun):
  // OMPI_COMM_WORLD_SIZE, PMIX_RANK or PMI_RANK is set.
  static bool LaunchedUnderMpi();

  // Joins the MPI job (MPI_Init) when LaunchedUnderMpi(), otherwise a
  // one-rank cluster without MPI.
  Cluster();
  ~Cluster();  // MPI_Finalize (after a barrier)
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool uses_mpi() const { return mpi_; }

  // Ranks != 0: reports a trial's new state to rank 0.
  void SendUpdate(int trial, const TrialState& state);
  // Ranks != 0: reports that this rank has run all its trials.
  void SendFinished();
  // Rank 0: takes one message if one is waiting. Returns false if none;
  // otherwise either *trial >= 0 and *state is set, or *trial == -1 and the
  // sending rank has finished.
  bool PollMessage(int* trial, TrialState* state);
  // Waits until every rank has called it.
  void Barrier();
  // Rank 0's `value` on every rank (every rank calls it).
  bool Broadcast(bool value);
  // Bytes from this rank to rank `to`, and their receipt there from `from`
  // (the cache build's parts; matched in order per pair of ranks).
  void SendBytes(int to, const std::string& bytes);
  std::string ReceiveBytes(int from);
  // Ends every rank of the job (after an error on one rank).
  [[noreturn]] void Abort(int exit_code);

 private:
  bool mpi_ = false;
  int rank_ = 0;
  int size_ = 1;
};

}  // namespace vvc::apps
