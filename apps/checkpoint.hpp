#pragma once
// Checkpoints of DEM mill runs (issue 6, "Faults"; keys in docs/case/dem.md, "Checkpoints
// and guards"): the full dem::MillCheckpoint (dem/state.hpp) in one HDF5 file, written
// atomically through io::H5Writer (<file>.partial, then rename), read back exactly with
// io::H5Reader; SIGINT/SIGTERM stop a run at the next step chunk with a final checkpoint;
// `--resume` continues a run from its checkpoint. Used by `millsim dem` and `millsim k`.
#include <string>

#include "apps/io/case.hpp"
#include "dem/run.hpp"
#include "dem/state.hpp"

namespace millsim::app {

struct CheckpointSettings {
  double interval_min = 15.0;  // dem.checkpoint.interval_min: wall-clock minutes between checkpoints (0: every chunk)
  bool keep = false;           // dem.checkpoint.keep: keep the checkpoint after a successful run
  dem::FaultLimits limits;     // dem.guards.max_overlap_fraction
};
// Reads dem.checkpoint.* and dem.guards.* (before Case::finish()).
CheckpointSettings read_checkpoint_settings(const io::Case& c);

// The checkpoint file of an output file: "run.h5" -> "run.ckpt.h5".
std::string checkpoint_path(const std::string& out);

// Writes the state atomically (with the case text, to check a resume against).
void write_checkpoint(const std::string& path, const dem::MillCheckpoint& ck, const std::string& case_text);
// Reads a checkpoint; throws io::H5Error if it is missing, damaged or of another case text.
dem::MillCheckpoint read_checkpoint(const std::string& path, const std::string& case_text);

// Runs dem::run_mill with checkpoints every settings.interval_min, --resume, SIGINT/SIGTERM
// handling and the numerical guards. Returns 0 and fills `result` when the run finished;
// otherwise prints why to stderr (`cmd` names the command) and returns the exit status:
// 128 + signal (130 SIGINT, 143 SIGTERM) after a stop with its final checkpoint, 3 after a
// numerical fault (the last good checkpoint is kept).
int run_mill_checkpointed(const io::Case& c, const dem::Scene& scene, dem::RunHooks hooks, int threads,
                          const std::string& out, bool resume, const CheckpointSettings& settings,
                          const std::string& cmd, dem::RunResult& result);
// After the final output was committed: removes the checkpoint unless settings.keep.
void finish_checkpoint(const std::string& out, const CheckpointSettings& settings);

}  // namespace millsim::app
