// A run or evaluation directory taken by this process (docs/RUN_DIRECTORY.md,
// "What vvc deletes"): its lock held, its manifest (core/owned_files.h) kept,
// every file written there claimed in the manifest first, and nothing that
// vvc did not write ever deleted, truncated or replaced.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "vvc/core/dir_lock.h"
#include "vvc/core/owned_files.h"

namespace vvc::apps {

// Manifest kinds.
inline constexpr const char kRunKind[] = "run";
inline constexpr const char kEvaluationKind[] = "evaluation";

// The files of each kind (besides the lock, the manifest and tb/'s event files).
const std::vector<std::string>& RunFileNames();
const std::vector<std::string>& EvaluationFileNames();

// The manifest of `dir`: its own, or for a directory written by a vvc of
// before manifests (2026-12-17) one recognised from its files (a resolved
// config.yaml beside a vvc status.txt for a run, beside an evaluation's
// summary.yaml for an evaluation); nullopt when the directory is not vvc's.
std::optional<core::Manifest> ReadOwnership(const std::string& dir);

class OwnedDirectory {
 public:
  enum class Mode {
    kNew,        // refuse a directory that holds a run (or evaluation) already
    kOverwrite,  // replace it: its listed files are removed first
    kResume,     // continue it: it must be vvc's, of this kind
  };

  // Checks, creates and locks `dir` for a `kind` directory. InputError,
  // before anything in it changes, when: it holds entries vvc did not write
  // (kNew, kOverwrite: named in the message; they are never removed), it is
  // another kind's, it holds one of this kind and mode is kNew, it is not
  // vvc's (kResume), or another process holds it. IoError when it cannot be
  // created or written. Removes temporary files of atomic writes cut short.
  // `what` names the directory in messages ("run directory").
  static OwnedDirectory Take(const std::string& dir, const std::string& kind, Mode mode,
                             const std::string& what);

  const std::string& dir() const { return dir_; }
  // `<dir>/<relative>`, listed in the manifest (written before this returns)
  // when it was not yet. IoError when an unlisted file of that name exists:
  // vvc writes only its own files.
  std::string Claim(const std::string& relative);
  // True when `relative` is one of the directory's own files.
  bool Owns(const std::string& relative) const { return manifest_.HasFile(relative); }
  // A subdirectory of the directory's own (listed, created, never a link).
  std::string ClaimDir(const std::string& relative);

 private:
  OwnedDirectory(std::string dir, core::DirectoryLock lock, core::Manifest manifest)
      : dir_(std::move(dir)), lock_(std::move(lock)), manifest_(std::move(manifest)) {}

  std::string dir_;
  core::DirectoryLock lock_;
  core::Manifest manifest_;
};

// Removes a run directory's own files (its manifest's, or a recognised one's:
// ReadOwnership) so that a new run can start there, leaving anything else;
// nothing when `dir` is missing or not vvc's. Used by the sweep for a trial
// that starts afresh. IoError when a removal fails.
void ClearRunDirectory(const std::string& dir);

}  // namespace vvc::apps
