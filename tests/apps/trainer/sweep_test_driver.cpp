// The sweep driver without the trainer (no LibTorch), for the tests:
//   sweep_test_driver <spec.yaml> <jobs> <out dir> <trainer exe> [--dry-run]
#include <cstdio>
#include <string>

#include "sweep.h"

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s <spec.yaml> <jobs> <out dir> <trainer exe> [--dry-run]\n", argv[0]);
    return 2;
  }
  vvc::apps::SweepArgs args;
  args.spec_path = argv[1];
  args.jobs = std::stoi(argv[2]);
  args.out_dir = argv[3];
  args.trainer_exe = argv[4];
  args.dry_run = argc > 5 && std::string(argv[5]) == "--dry-run";
  return vvc::apps::RunSweep(args);
}
