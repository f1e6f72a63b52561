// vvc-opf-worker: one worker process of the parallel reference-action solve.
// Started by opf::SolveReferenceSteps (reference_solver.h), never by hand:
//   vvc-opf-worker --job <job file> --progress-fd <fd>
// The protocol (job file, part file, progress lines, exit status) is in
// vvc/opf/reference_worker.h.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "vvc/core/blas_threads.h"
#include "vvc/opf/reference_worker.h"

int main(int argc, char** argv) {
  std::string job;
  int fd = -1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--job") {
      job = argv[i + 1];
    } else if (flag == "--progress-fd") {
      char* end = nullptr;
      const long v = std::strtol(argv[i + 1], &end, 10);
      if (end != argv[i + 1] && *end == '\0' && v >= 0 && v < 1 << 20) fd = static_cast<int>(v);
    }
  }
  if (argc != 5 || job.empty() || fd < 0) {
    std::fprintf(stderr,
                 "usage: %s --job <job file> --progress-fd <fd>\n"
                 "(a worker of the reference-action cache, started by the vvc libraries)\n",
                 argc > 0 ? argv[0] : "vvc-opf-worker");
    return 2;
  }
  // One OpenBLAS thread (MUMPS's BLAS): the workers are one process per core
  // already, and OpenBLAS's own threads only fight them (measured: a 990-bus
  // cache day 5.7 s with one thread, 8-13 s with two).
  vvc::core::SetBlasThreads(1);
  return vvc::opf::RunReferenceWorker(job, fd);
}
