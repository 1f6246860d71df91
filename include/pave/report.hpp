// What pavecloud writes for people and their tools (files go out here; see CONTRACT.md).
// Every writer is atomic (temporary file, then rename). Thread-safe: pure functions.
#pragma once

#include "pave/pipeline.hpp"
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

// A POSES.json read back, in frame order: the transforms, the frame files, and how the frames fall
// into sections.
struct PosesFile {
  std::vector<RigidTransform> transforms;
  // "file" of each frame ("" when absent): a relative name that is not found as written is taken
  // from the POSES.json's folder when it is there.
  std::vector<std::string> files;
  std::vector<int>
      sectionOf; // from "section" when every frame has one, else split where "registered" is false
};

// Reads a POSES.json. Throws pave::Error naming the file and the JSON place on a malformed file.
PosesFile readPosesFile(const std::filesystem::path& file);
// Its transforms only.
std::vector<RigidTransform> readPoses(const std::filesystem::path& file);

// REPORT.json of CONTRACT.md ("schema": "pavecloud.report/1"): every distress with its class,
// measurements, severity and outline, the per-interval rut depths (`sections`), the transverse
// profiles, how the cloud was oriented, and the stage times. Coordinates are the input's own
// (results in a levelled frame are mapped back; no hidden offset). "method" is the one that ran
// (Detection::method).
std::string reportJson(const PointCloud& input, const Detection& detection, const std::string& inputName);
void writeReport(const std::filesystem::path& file, const PointCloud& input, const Detection& detection,
                 const std::string& inputName);

// LABELS.ply of CONTRACT.md: every input point in input order, x y z as read (double unless the
// input was float), int class, int distress. The points the reader dropped (PointCloud::dropped) are
// written at their input indices with their coordinates as read (NaN, inf or 0), class −1 (not road)
// and distress 0.
void writeLabels(const std::filesystem::path& file, const PointCloud& input, const Detection& detection);

} // namespace pave
