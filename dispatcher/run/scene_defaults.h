// Keys a job leaves at their defaults, filled from the scene file by engines that can read them
// (Blender: resolution with its percentage, samples, current frame, frame range, output depth,
// colour management). Only a job file's key or a command-line option wins over the file.
#pragma once

#include "dispatcher/mpi/communicator.h"
#include "dispatcher/run/job.h"

#include <string>
#include <vector>

namespace dispatcher {

// Fills the keys the user did not set from `d`; returns notes saying where the values came
// from (and which of the user's values win over the file's). Throws Error: frames = "scene"
// from an engine that names no range; PNG/TIFF output of a scene whose colour management
// cannot be reproduced.
std::vector<std::string> apply_scene_defaults(Job& job, const SceneDefaults& d);

// The first worker (rank 1; rank 0 when alone) asks the engine, after start_early on every rank
// that renders, and every rank applies the same answer, so the job, `ej` and the partition are
// the same everywhere. Rank 0 prints the notes when `verbose`. Returns the error, the same on every
// rank; empty when all went well.
std::string adopt_scene_defaults(Job& job, EngineJob& ej, Engine& engine, const Communicator& comm,
                                 bool verbose);

// The answer as text and back (for the broadcast; also the report).
std::string to_text(const SceneDefaults& d);
SceneDefaults scene_defaults_from_text(const std::string& text);

}  // namespace dispatcher
