#include "vvc/core/blas_threads.h"

#include <dlfcn.h>

#include "vvc/core/error.h"

namespace vvc::core {

namespace {

// An OpenBLAS function of the process. The global scope first; then the
// libraries by name, because a library opened RTLD_LOCAL (as Python opens
// the modules that bring LibTorch and numpy, and so OpenBLAS) is not in it.
void* OpenBlasSymbol(const char* name) {
  if (void* f = dlsym(RTLD_DEFAULT, name)) return f;
  for (const char* lib : {"libopenblas.so.0", "libblas.so.3", "libopenblas.so"}) {
    if (void* handle = dlopen(lib, RTLD_LAZY | RTLD_NOLOAD)) {
      void* f = dlsym(handle, name);
      dlclose(handle);  // RTLD_NOLOAD took one more reference; the library stays loaded
      if (f) return f;
    }
  }
  return nullptr;
}

}  // namespace

bool SetBlasThreads(int threads) {
  if (threads < 1) throw InputError("blas threads must be >= 1, got " + std::to_string(threads));
  auto set = reinterpret_cast<void (*)(int)>(OpenBlasSymbol("openblas_set_num_threads"));
  if (!set) return false;
  set(threads);
  return true;
}

int BlasThreads() {
  auto get = reinterpret_cast<int (*)()>(OpenBlasSymbol("openblas_get_num_threads"));
  return get ? get() : 0;
}

std::string BlasDescription() {
  using GetString = char* (*)();
  auto get_config = reinterpret_cast<GetString>(OpenBlasSymbol("openblas_get_config"));
  auto get_core = reinterpret_cast<GetString>(OpenBlasSymbol("openblas_get_corename"));
  if (!get_config) return "unknown";
  std::string s = std::string("openblas ") + get_config();
  if (get_core) s += std::string(" core=") + get_core();
  return s;
}

}  // namespace vvc::core
