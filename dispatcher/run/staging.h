// Scenes where there is no shared file system: rank 0 sends every host that needs them, once,
// the scene and every file it reads (the engine says which), and the ranks there render from
// a private copy. Files travel with their hash; a host that already holds a file with that
// hash keeps it. The copy mirrors the original absolute paths under a directory of its own,
// so that relative paths between the files (#include "x.inc", Blender's //textures/) hold.
#pragma once

#include "dispatcher/mpi/communicator.h"
#include "dispatcher/run/job.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher {

struct StagedFile {
  std::filesystem::path path;  // the original, absolute
  std::uint64_t size = 0;
  std::string hash;  // of the contents (FNV-1a 64, hex)
};

// What one job sends: every file, with its size and hash. Its id names the copy.
struct Manifest {
  std::vector<StagedFile> files;
  std::string id() const;  // a hash of the whole list
  std::string encode() const;
  static Manifest decode(const std::string& text);  // throws Error
};

// Reads and hashes each file. Throws Error naming a file that cannot be read.
Manifest make_manifest(const std::vector<std::filesystem::path>& files);

// A host's store of staged files: objects/<size>-<hash> and, per manifest, jobs/<id>/<the
// original absolute path> (hard links to the objects). Private to this user (0700).
class StageStore {
public:
  explicit StageStore(std::filesystem::path root);  // throws Error
  static std::filesystem::path default_root();      // $TMPDIR or /tmp, dispatcher-stage-<uid>
  // Indices of the manifest's files this store lacks (its hash checked on what it has).
  std::vector<std::size_t> missing(const Manifest& m) const;
  // Keeps one file's bytes; throws Error when they do not match the manifest's hash.
  void put(const StagedFile& file, const std::vector<std::uint8_t>& bytes) const;
  // Links every file of the manifest into its job tree (idempotent, safe beside another
  // process doing the same).
  void link(const Manifest& m) const;
  // Where `original` is in the job tree of manifest `m`.
  std::filesystem::path staged(const Manifest& m, const std::filesystem::path& original) const;

private:
  std::filesystem::path object(const StagedFile& file) const;
  std::filesystem::path root_;
};

// What staging did, measured on rank 0.
struct StageReport {
  bool staged = false;
  int hosts = 0;                  // hosts that received a copy
  int files = 0;                  // in the manifest
  std::uint64_t scene_bytes = 0;  // the manifest's total size
  std::uint64_t sent_bytes = 0;   // what went over the network
  int files_kept = 0;             // files hosts already had (by hash), summed over hosts
  double seconds = 0;             // from the first check to the last host's copy in place
};

// Every rank: when a rank cannot read the job's input or scene (or `stage` is true), sends
// the files to the hosts that need them and changes `input` and `settings` on those hosts'
// ranks so that the job loads from the copy. Returns the error, on every rank, when staging is
// refused (--no-stage) or fails; rank 0's own problems with the job are left to the load step.
std::string stage_scene(std::filesystem::path& input, std::vector<Setting>& settings,
                        const Communicator& comm, StageReport& report);

}  // namespace dispatcher
