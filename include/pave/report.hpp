// What pavecloud writes for people and their tools (files go out here; see CONTRACT.md).
// Every writer is atomic (temporary file, then rename). Thread-safe: pure functions.
#pragma once

#include "pave/stitch.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace pave {

// POSES.json of CONTRACT.md: per input frame, in input order, the 4 × 4 transform from its raw
// coordinates into its section's coordinates, with the section, whether it was registered onto its
// predecessor and, if not, why; plus the sections' files, stage times and notes.
void writePoses(const std::filesystem::path& file, const std::vector<std::string>& frameFiles,
                const std::vector<std::string>& sectionFiles, const Stitched& stitched);

// Reads the transforms back from a POSES.json (in frame order). Throws pave::Error naming the file
// and the JSON place on a malformed file.
std::vector<RigidTransform> readPoses(const std::filesystem::path& file);

} // namespace pave
