// OpenBLAS's thread count, set and read in the running process.
//
// OpenBLAS (Debian's libblas.so.3 when libopenblas0 is installed) runs the
// GEMMs of LibTorch and the BLAS calls of MUMPS. Its own threads fight
// LibTorch's and the other processes of a sweep on a small machine (one SAC
// update was 10x slower with both at 2), so the apps pin it to one thread at
// start. The functions are looked up at run time, so a process without
// OpenBLAS (another BLAS, or none loaded yet) is not an error.
#pragma once

#include <string>

namespace vvc::core {

// Sets OpenBLAS's thread count. False when the process has no OpenBLAS
// (nothing to set). Throws InputError for threads < 1.
bool SetBlasThreads(int threads);

// OpenBLAS's thread count, or 0 when the process has no OpenBLAS.
int BlasThreads();

// "openblas <config> core=<name>" when OpenBLAS is the process's BLAS, else "unknown".
std::string BlasDescription();

}  // namespace vvc::core
