// Synthetic pavements with exact ground truth, and the sensors that observe them (issue 3).
//
// No public data set has structured-light sweeps or UAV road clouds with measured distresses, so
// pavecloud makes its own: a seeded surface model, two sensor models, and the truth beside them.
//
// Coordinate frames. The lane frame: x across the lane from its left edge, y along the lane, z up; metres.
// (For a UAV road the same "road frame" is used for the carriageway, mapped into a projected CRS
// by RoadSurvey::roadToWorld.) A camera frame: x along the image columns, y along the image rows,
// z along the optical axis toward the road (range), metres, as a structured-light camera delivers it.
// Depths are vertical and positive downward; areas, lengths and perimeters are in the horizontal
// (map) projection; angles in radians; fractions in 0..1.
//
// Classes follow CONTRACT.md: -1 not road, 0 intact road, 1 rut, 2 pothole, 3 crack. A location
// belongs to a distress where that distress alone lowers the surface by at least
// SurfaceParams::footprintDepth; heave beside a rut, manhole covers and markings are intact road.
//
// Randomness: every random choice is a pure function of the seed and of the index of the thing drawn
// (a counter-based SplitMix64 hash, no std:: distributions), so a seed gives the same result, and the
// same bytes on disk, on any thread count and any run.
//
// Thread-safety: a Surface is immutable once made; its const functions may be called concurrently.
// The make*/render* functions run parallel loops through TBB internally and are reentrant.
#pragma once

#include "pave/core.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pave::synth {

// ---------------------------------------------------------------------------------------------
// Classes and features

enum class PointClass : std::int8_t { NotRoad = -1, Intact = 0, Rut = 1, Pothole = 2, Crack = 3 };
std::string_view className(PointClass c); // "not_road", "intact", "rut", "pothole", "crack"

// What the surface is made of at a location (intact road is asphalt, a marking or a manhole).
enum class Feature : std::uint8_t { Asphalt = 0, Marking = 1, Manhole = 2 };

// ---------------------------------------------------------------------------------------------
// Surface model

// smooth: worn fine-graded (the first paper's low-texture scene); dense: dense-graded asphalt;
// open-graded: porous friction course; chip-seal: surface dressing, 6–14 mm chips densely packed,
// standing 1–3 mm proud, sharp; tined-concrete: smooth mortar with transverse grooves ~3 mm wide and
// deep every 13–26 mm (random); worn: polished by traffic, flattened aggregate, little relief.
enum class TexturePreset { Smooth, Dense, OpenGraded, ChipSeal, TinedConcrete, Worn };
inline constexpr std::array<TexturePreset, 6> kTexturePresets{
    TexturePreset::Smooth,   TexturePreset::Dense,         TexturePreset::OpenGraded,
    TexturePreset::ChipSeal, TexturePreset::TinedConcrete, TexturePreset::Worn};
std::string_view texturePresetName(TexturePreset p);     // "smooth", "dense", "open-graded", "chip-seal", ...
std::vector<std::string> texturePresetNames();           // every preset's name, in kTexturePresets order
TexturePreset parseTexturePreset(std::string_view name); // throws pave::Error on an unknown name

// Rounded: elliptic caps partly embedded in the binder, sizes ∝ d⁻³ (a graded mix). Chip: angular
// flat-topped chips (convex polygons of 5–8 sides) with steep sides, sizes uniform (one-size aggregate).
enum class StoneShape : std::uint8_t { Rounded, Chip };

// Macrotexture: exposed aggregate plus a random field with a road-texture spectrum (ISO 13473
// macrotexture, wavelengths 0.5–50 mm), rendered once into a raster and read by bilinear lookup.
struct TextureParams {
  double cell = 0.0005;          // m, raster cell; wavelengths below 2 cells are not represented
  double wavelengthMin = 0.0005; // m, shortest wavelength of the random field
  double wavelengthMax = 0.05;   // m, longest wavelength of the random field
  double peakWavelength = 0.01;  // m, the field's amplitude rises ∝ λ up to here and falls ∝ 1/λ above
  double fieldRms = 0.0005;      // m, RMS of the random field (binder, fines), 0.2–2 mm
  double stoneMin = 0.002;       // m, smallest exposed aggregate
  double stoneMax = 0.012;       // m, largest exposed aggregate
  double stoneCover = 0.5;       // fraction of the area covered by exposed stones
  double stoneExposure = 0.2;    // stone protrusion / stone size
  double voidCover = 0.02;       // fraction of the area in surface voids (open-graded mixes)
  double voidDepth = 0.3;        // void depth / void size
  double reflectance = 0.2;      // mean reflectance of the asphalt, 0..1
  StoneShape stoneShape = StoneShape::Rounded;
  // Tined grooves across the lane (lines of constant y, transverse tining); none while grooveDepth is 0.
  double grooveWidth = 0;          // m, at the surface (each groove 0.85–1.15 of it)
  double grooveDepth = 0;          // m (each groove 0.8–1.2 of it)
  double grooveSpacingMin = 0.013; // m, centre to centre, drawn uniformly between min and max
  double grooveSpacingMax = 0.026; // m
};
TextureParams texturePreset(TexturePreset p, double cell = 0.0005);

// A rut along a wheel path: transverse profile depth·(1 − (2u / width)²)² for |u| < width/2 (u = x −
// centre line; smooth, flat-bottomed, zero slope at the edges), optional heave shoulders of the same
// shape beside it, each heaveWidth wide; depth, width and centre line vary slowly along y.
struct Rut {
  int id = 1;
  double wheelPath = 0.9;           // m, x of the centre line (mean)
  double depth = 0.015;             // m, nominal depth at the centre line
  double width = 0.6;               // m, nominal width where the depression ends
  double heave = 0.0;               // m, height of the shoulders beside the rut; 0: none
  double heaveWidth = 0.2;          // m, width of each shoulder
  double start = -1e9;              // m, y where the rut begins
  double end = 1e9;                 // m, y where the rut ends
  double taper = 0.5;               // m, depth and heave grow from 0 over this length at each end
  double depthVariation = 0.25;     // fraction, amplitude of the slow change of depth along y
  double widthVariation = 0.15;     // fraction, amplitude of the slow change of width along y
  double wander = 0.05;             // m, amplitude of the lateral wander of the centre line
  double variationWavelength = 4.0; // m, wavelength of those changes
  double phase = 0.0;               // rad, phase of those changes
};

// A pothole: an irregular (star-shaped) outline, steep walls and a shallow bowl-shaped bottom.
struct Pothole {
  int id = 1;
  Eigen::Vector2d centre{1.0, 0.3};   // m
  double diameter = 0.4;              // m, mean outline diameter (150–1000 mm)
  double depth = 0.04;                // m, at the deepest point (15–100 mm)
  double wallWidth = 0.02;            // m, horizontal run of the wall from the rim to the bottom
  double bowl = 0.3;                  // fraction the bottom rises from the centre toward the wall
  std::array<double, 4> lobes{};      // fraction, amplitudes of outline harmonics 2, 3, 4, 5
  std::array<double, 4> lobePhases{}; // rad
};

// A crack: polylines (branch 0 the main crack, others branch off it) with a parabolic cross-section.
struct CrackBranch {
  std::vector<Eigen::Vector2d> points; // m, the centre line
  double widthScale = 1.0;             // fraction of the crack's width and depth on this branch
  bool startFree = true;               // false where the branch starts on another branch (no taper)
};
struct Crack {
  int id = 1;
  std::vector<CrackBranch> branches;
  double width = 0.008; // m, at the surface (3–25 mm)
  double depth = 0.01;  // m, at the centre line (2–20 mm)
  double taper = 0.04;  // m, width and depth grow from 0 over this length at each free end
};

// A manhole cover's outline (a square one's sides along the pattern's axes) and its anti-slip pattern:
// a grid of ribs, raised squares of half the period in a chequerboard, or none. A gully grating is a
// cover of parallel bars (patternLine wide, one per patternPeriod, along the pattern's v axis) over
// slots open down to gapDepth.
enum class CoverShape : std::uint8_t { Round, Square };
enum class CoverPattern : std::uint8_t { Ribbed, Chequered, Plain, Grating };

// A manhole: a cover with a raised anti-slip pattern, a deep gap ring, a steel frame (sharp edges).
struct Manhole {
  Eigen::Vector2d centre{1.9, 0.3};     // m
  double coverDiameter = 0.6;           // m
  double gap = 0.005;                   // m, width of the ring gap between the cover and the frame
  double gapDepth = 0.03;               // m, below the road
  double frameWidth = 0.05;             // m, of the steel frame ring outside the gap
  double coverOffset = -0.004;          // m, cover top relative to the road (negative: sunk)
  double frameOffset = -0.001;          // m, frame top relative to the road
  double patternHeight = 0.003;         // m, height of the pattern ribs on the cover
  double patternPeriod = 0.04;          // m, rib spacing
  double patternLine = 0.008;           // m, rib width
  double patternAngle = 0.0;            // rad, rib grid orientation (and a square cover's)
  double reflectance = 0.35;            // cast iron, 0..1
  CoverShape shape = CoverShape::Round; // coverDiameter: a square cover's side
  CoverPattern pattern = CoverPattern::Ribbed;
};

// A painted lane marking: a rectangle raised 1–3 mm, smoother than the asphalt, bright.
struct Marking {
  Eigen::Vector2d centre{0.3, 0.3}; // m
  double length = 10.0;             // m, along its axis
  double width = 0.15;              // m
  double angle = 0.0;               // rad, of its axis from +y toward +x
  double thickness = 0.002;         // m, raised above the surface
  double smoothing = 0.3;           // fraction of the texture that shows through the paint
  double edge = 0.001;              // m, width of the edge transition
  double reflectance = 0.85;        // 0..1
};

// Swell: a smooth undulation of the intact surface, part of baseHeight (so distress depths are
// measured below the swollen surface). Plane waves and Gaussian bumps, wavelengths 0.5–4 m.
struct SwellWave {
  double amplitude = 0;  // m, peak
  double wavelength = 2; // m
  double angle = 0;      // rad, of the wave's direction (its crests' normal) from +x toward +y
  double phase = 0;      // rad
};
struct SwellBump {
  Eigen::Vector2d centre{0, 0}; // m
  double height = 0;            // m, at the centre (negative: a dip)
  double radius = 0.5;          // m, σ of the Gaussian
};
struct Swell {
  std::vector<SwellWave> waves;
  std::vector<SwellBump> bumps;
  bool empty() const { return waves.empty() && bumps.empty(); }
};
// A swell of 2–3 waves and 0–2 bumps drawn from the seed over `area` (m), scaled so that it never
// exceeds `amplitude` (m) anywhere; empty for an amplitude of 0.
Swell drawSwell(double amplitude, const Eigen::AlignedBox2d& area, std::uint64_t seed);

struct SurfaceParams {
  double width = 3.75;      // m, lane (or carriageway) width, x in [0, width]
  double length = 0.6;      // m, y in [0, length]; the truth is measured inside this rectangle
  double margin = 0.25;     // m, surface modelled around the rectangle (sensor footprints overhang it)
  double crossSlope = 0.02; // m/m, height falls with x (toward the right edge), or from the crown
  bool crown = false;       // true: height falls from x = width/2 toward both edges
  double grade = 0.0;       // m/m, height rises with y
  double gradeChange = 0.0; // 1/m, grade changes linearly along y (a vertical curve)
  double elevation = 0.0;   // m, base height at (0, 0)
  double sag = 0.0; // m, transverse sag: the middle (x = width/2) lies this far below the edges, parabolic
  Swell swell;      // none by default
  TextureParams texture;
  std::vector<Rut> ruts;
  std::vector<Pothole> potholes;
  std::vector<Crack> cracks;
  std::vector<Manhole> manholes;
  std::vector<Marking> markings;
  double footprintDepth = 0.001; // m, a location belongs to a distress where it is at least this deep
  double binSize = 0.032;        // m, cell of the index that finds the shapes near a location
  std::uint64_t seed = 1;        // texture seed
};

// The surface at one location.
struct SurfacePoint {
  double z = 0;                        // m, height
  PointClass cls = PointClass::Intact; // class per CONTRACT.md
  int distress = 0;                    // id of the distress the location belongs to, 0 none
  Feature feature = Feature::Asphalt;  // what the intact surface is made of there
  float reflectance = 0;               // 0..1
};

namespace detail {
struct SurfaceData;
}

// An immutable height field z = height(x, y) with its labels. Copies share the same data; a
// default-constructed Surface is empty (assign one from makeSurface before use).
class Surface {
public:
  Surface() = default;
  explicit Surface(std::shared_ptr<const detail::SurfaceData> data) : data_(std::move(data)) {}

  const SurfaceParams& params() const;
  double height(double x, double y) const;     // m, the surface
  double baseHeight(double x, double y) const; // m, slopes, sag and swell: no texture, distresses or features
  double intactHeight(double x, double y) const; // m, the surface without its distresses
  SurfacePoint sample(double x, double y) const;
  // m ≥ 0, how far distress `id` alone lowers the surface at (x, y); 0 outside it or for an unknown id.
  double distressDepth(int id, double x, double y) const;
  // m, the lowest and highest the surface can be anywhere (conservative bounds).
  double minHeight() const;
  double maxHeight() const;
  // m, x and y extent of the modelled surface (the rectangle plus the margin).
  Eigen::AlignedBox2d domain() const;

  const detail::SurfaceData& data() const { return *data_; } // for src/synth only

private:
  std::shared_ptr<const detail::SurfaceData> data_;
};

// Renders the texture raster and indexes the shapes. Throws pave::Error when the texture raster would
// exceed ~400 M cells (choose a coarser TextureParams::cell) or a parameter is out of range.
Surface makeSurface(const SurfaceParams& params);

// First intersection of the ray origin + t·direction (t ≥ 0, lane frame) with the surface, found by
// marching the ray through the index cells at `step` horizontal resolution and refining the bracket
// (Illinois regula falsi), so sharp edges (manhole gap, pothole walls) are hit where they are.
// `wall` (optional) is set when the hit is on a near-vertical face. nullopt when the ray misses.
std::optional<Eigen::Vector3d> castRay(const Surface& surface, const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& direction, double step = 0.0005,
                                       bool* wall = nullptr);

// ---------------------------------------------------------------------------------------------
// Distresses drawn from a seed

// Ranges the draws are made from (uniformly).
struct DistressRanges {
  double rutDepthMin = 0.003, rutDepthMax = 0.040;            // m
  double rutWidthMin = 0.3, rutWidthMax = 1.0;                // m
  double rutLengthMin = 2.0, rutLengthMax = 8.0;              // m (UAV roads; lane ruts span the lane)
  double heaveChance = 0.5;                                   // probability a rut has heave
  double heaveMin = 0.002, heaveMax = 0.008;                  // m
  double potholeDiameterMin = 0.15, potholeDiameterMax = 1.0; // m
  double potholeDepthMin = 0.015, potholeDepthMax = 0.100;    // m
  double crackWidthMin = 0.003, crackWidthMax = 0.025;        // m
  double crackDepthMin = 0.002, crackDepthMax = 0.020;        // m
  double crackLengthMin = 0.3, crackLengthMax = 3.0;          // m
  double branchChance = 0.5;                                  // probability a crack branches
};

// The first paper's three scenarios (§3.2): smooth low-texture pavement, a manhole cover, a marked
// section; and a gully grating in the lane.
enum class Scenario { Smooth, Manhole, Marking, Grating };
std::string_view scenarioName(Scenario s);     // "smooth", "manhole", "marking", "grating"
Scenario parseScenario(std::string_view name); // throws pave::Error on an unknown name

// A lane for a frame sweep: ruts along both wheel paths spanning the lane, potholes and cracks nearby
// (never overlapping each other, the manhole or the markings).
struct LaneParams {
  Scenario scenario = Scenario::Smooth;
  double width = 3.75;                    // m
  double length = 0.6;                    // m, the sweep's footprint along the lane
  double crossSlope = 0.02;               // m/m
  double grade = 0.01;                    // m/m
  std::optional<TexturePreset> texture{}; // default: Smooth for the smooth scenario, else Dense
  double textureCell = 0.0005;            // m
  int ruts = 2;                           // 0, 1 (left wheel path) or 2
  int potholes = 1;                       // count
  int cracks = 1;                         // count
  double trackWidth = 1.8;                // m, between the two wheel paths' centres
  DistressRanges ranges{
      .potholeDiameterMin = 0.15, .potholeDiameterMax = 0.4, .crackLengthMin = 0.15, .crackLengthMax = 0.5};
  // Covers and markings drawn from the wide ranges of drawFrameSweep (round or square covers of
  // 0.5–0.9 m, gaps 3–20 mm wide and 5–30 mm deep, ribbed, chequered or plain; markings 0.1–0.3 m
  // wide, raised 0.5–3 mm, with edges of 1–8 mm) instead of the paper-like ones.
  bool variety = false;
};
SurfaceParams laneSurface(const LaneParams& lane, std::uint64_t seed);

// ---------------------------------------------------------------------------------------------
// Sensor (a): area-array structured-light camera (SICK Visionary-S class)

struct CameraParams {
  int columns = 640;            // pixels, along camera x
  int rows = 512;               // pixels, along camera y
  double fovX = 1.1171986;      // rad, 2·atan(0.375 / 0.6): 0.75 m across at 0.6 m
  double fovY = 0.9272952;      // rad, 2·atan(0.3 / 0.6): 0.6 m along at 0.6 m
  double workingDistance = 0.6; // m, nominal height of the camera above the road
  double rangeNoise = 0.0001;   // m, σ of the range along the optical axis
  double dropout = 0.002;       // fraction of pixels lost at random
  double edgeDropout = 0.5;     // probability a pixel on a near-vertical face is lost
  double outliers = 0.0005;     // fraction of pixels returned as spikes
  double outlierMin = 0.01;     // m, smallest spike, along the pixel ray
  double outlierMax = 0.05;     // m, largest spike
  double intensityNoise = 0.02; // σ of the intensity, 0..1 scale
  double marchStep = 0.0005;    // m, horizontal step of the ray march
};

// A hand-held sweep across the lane (along x), frames in sweep order.
struct SweepParams {
  int frames = 8;               // count
  double overlap = 0.4;         // fraction of a frame's width shared with the next
  double positionJitter = 0.01; // m, σ of the camera position in x and y
  double heightJitter = 0.01;   // m, σ of the working distance
  double tiltJitter = 0.0175;   // rad, σ of roll and of pitch (1°)
  double yawJitter = 0.035;     // rad, σ of the rotation about the vertical (2°)
  double roll = 0, pitch = 0;   // rad, the camera's mean tilt about the lane's y and x axes, every frame
};

// One frame as the sensor delivers it, plus its truth (not in the frame file).
struct Frame {
  PointCloud cloud;            // camera frame, m, float32 values; attribute "intensity" (0..1); disordered
  std::vector<PointClass> cls; // per point, the class of the surface location hit
  std::vector<std::int32_t> distress;                       // per point, the distress id, 0 none
  std::vector<Feature> feature;                             // per point
  std::vector<std::uint8_t> outlier;                        // per point, 1 for a spike
  RigidTransform cameraToLane = RigidTransform::Identity(); // maps cloud coordinates into the lane frame
};

// Camera poses (camera → lane) of a sweep centred on the lane's rectangle.
std::vector<RigidTransform> sweepPoses(const Surface& surface, const CameraParams& camera,
                                       const SweepParams& sweep, std::uint64_t seed);

// Casts every pixel's ray; noise, dropouts and spikes are drawn per pixel from (seed, pixel), the
// point order is a seeded shuffle. Points are rounded to float32 so memory and file agree exactly.
Frame renderFrame(const Surface& surface, const RigidTransform& cameraToLane, const CameraParams& camera = {},
                  std::uint64_t seed = 1);

// The LABELS.ply-like cloud of a frame: x y z (camera frame, float32), int class, int distress,
// uchar feature, uchar outlier, in the frame's point order.
PointCloud frameLabels(const Frame& frame);

// ---------------------------------------------------------------------------------------------
// Ground truth

// One distress, measured on the generated surface over its footprint (depth ≥ footprintDepth) by
// dense numeric integration, clipped to the surface rectangle [0, width] × [0, length].
struct DistressTruth {
  int id = 0;
  PointClass cls = PointClass::Intact;
  double maxDepth = 0;  // m, deepest point below the intact surface (vertical)
  double meanDepth = 0; // m, volume / area
  double area = 0;      // m², footprint
  double volume = 0;    // m³, ∫ depth over the footprint
  double perimeter = 0; // m, length of the footprint outline (marching squares)
  double length = 0;    // m, ruts: extent along the lane; cracks: centre-line length; potholes: diameter
  double width = 0;     // m, ruts and cracks: area / length; potholes: smallest caliper width
  double diameter = 0;  // m, largest distance between two footprint points
  double slope = 0;     // rad, slope of the base surface at the centroid
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();    // m, footprint centroid; z on the surface
  Eigen::Vector3d deepest = Eigen::Vector3d::Zero();     // m, the deepest point
  std::vector<Eigen::Vector2d> polygon;                  // m, footprint outline (ruts, potholes)
  std::vector<std::vector<Eigen::Vector2d>> centreLines; // m, cracks: the branches' centre lines
};

struct TruthParams {
  double cell = 0.001;   // m, integration cell (cracks use at most width/20)
  double maxCells = 4e7; // per distress; the cell grows to stay below it
  // Where to measure: the lattice nodes (x, y) for which this is true, inside the rectangle; empty: the
  // whole rectangle. A sensor's field of view here gives the part of each distress in view (area,
  // volume, perimeter with the cut, crack length; the polygons stay whole). Called concurrently.
  std::function<bool(double x, double y)> region;
};
std::vector<DistressTruth> measureDistresses(const Surface& surface, const TruthParams& params = {});

// ---------------------------------------------------------------------------------------------
// A frame sweep with its truth, and the files

struct FrameSweepParams {
  std::uint64_t seed = 1;
  LaneParams lane;
  CameraParams camera;
  SweepParams sweep;
  TruthParams truth;
};

struct FrameSweep {
  FrameSweepParams params;
  Surface surface;                       // the lane, lane frame
  std::vector<Frame> frames;             // in sweep order
  std::vector<DistressTruth> distresses; // lane frame
};
FrameSweep makeFrameSweep(const FrameSweepParams& params = {});

// `params` with the sweep drawn from params.seed (lane.variety set), varied more than roads are: the
// scenario (smooth, manhole, marking, grating), the texture (all six presets), cross slope 0–4 % either
// way, grade ±6 %, the cover or grating and the markings from LaneParams::variety's ranges, a camera
// tilted up to 6° in any direction, its working distance ±50 mm, overlap 25–60 % and as many frames
// as span the lane at that overlap. The camera model, noise and truth settings are kept.
FrameSweepParams drawFrameSweep(const FrameSweepParams& params);

// The truth document (schema "pavecloud.synth.frames/1", see docs/synth.md).
std::string frameSweepTruthJson(const FrameSweep& sweep);
// Writes DIR/frame_000.ply … (x y z float32, intensity float32), DIR/frame_000_labels.ply …,
// DIR/poses.json (POSES.json of CONTRACT.md, camera → lane) and DIR/truth.json. Creates DIR.
void writeFrameSweep(const FrameSweep& sweep, const std::filesystem::path& dir);

// ---------------------------------------------------------------------------------------------
// Sensor (b): a UAV/SfM-like road cloud in a projected CRS (the second paper, §2–3)

// The unit of a road's CRS coordinates (x, y and z): metres in WGS 84 / UTM, or feet in a US state
// plane: international feet in EPSG 2994 (NAD83(HARN) / Oregon GIC Lambert (ft)), US survey feet in
// EPSG 2903 (NAD83(HARN) / New Mexico Central (ftUS)). Measures (depths, areas, ...) stay in metres.
enum class LengthUnit { Metre, Foot, UsSurveyFoot };
std::string_view lengthUnitName(LengthUnit u);     // "m", "ft", "us-ft"
LengthUnit parseLengthUnit(std::string_view name); // throws pave::Error on an unknown name
double metresPerUnit(LengthUnit u);                // 1, 0.3048, 1200/3937

struct RoadParams {
  std::uint64_t seed = 1;
  double length = 30.0;                 // m, along the road
  double width = 7.0;                   // m, carriageway (two lanes)
  double spacing = 0.01;                // m, mean point spacing, 5–20 mm
  double noise = 0.003;                 // m, σ of each coordinate, 2–5 mm
  double grade = 0.07;                  // m/m at the start (the paper's road: ~7 %, up to 13 %)
  double gradeEnd = 0.09;               // m/m at the end (a vertical curve)
  double superelevation = 0.03;         // m/m, one-sided cross slope, falling toward x = width
  double kerbHeight = 0.15;             // m
  double kerbWidth = 0.15;              // m
  double sidewalkWidth = 1.5;           // m, on the left, with a retaining wall behind it
  double wallHeight = 2.0;              // m
  double vergeWidth = 2.0;              // m, grass on the right, with shrubs, trees and poles
  double easting = 734800.0;            // road start in the CRS, in its unit (Artvin, the paper's site)
  double northing = 4563000.0;          // CRS unit
  double elevation = 420.0;             // CRS unit
  double azimuth = 0.6;                 // rad, road direction clockwise from grid north
  int utmZone = 37;                     // WGS 84 / UTM zone (north), EPSG 32600 + zone (metres only)
  LengthUnit units = LengthUnit::Metre; // feet: the state-plane CRS of LengthUnit (see statePlaneRoad)
  bool wall = true;                     // false: no retaining wall, the sidewalk runs on to the cloud's edge
  bool variety = false; // the parameters were drawn from the seed (drawRoad sets it; truth.json says so)
  TexturePreset texture = TexturePreset::Dense;
  double textureCell = 0.004;    // m
  double potholesPer100m = 10;   // count per 100 m of road
  double rutsPer100m = 7;        // count per 100 m
  double cracksPer100m = 10;     // count per 100 m
  double manholesPer100m = 3;    // count per 100 m
  double treesPer100m = 4;       // count per 100 m
  double shrubsPer100m = 8;      // count per 100 m
  double polesPer100m = 3;       // count per 100 m
  bool markings = true;          // edge lines and a dashed centre line
  double densityVariation = 0.3; // fraction of points lost where the SfM cloud is thinnest
  double strayPoints = 0.0001;   // fraction of floating SfM outliers
  DistressRanges ranges{.rutDepthMin = 0.005};
};

// ASPRS LAS classification codes written to the "classification" attribute.
enum class LasClass : std::uint8_t {
  Ground = 2,
  LowVegetation = 3,
  MediumVegetation = 4,
  HighVegetation = 5,
  Building = 6,
  LowNoise = 7,
  RoadSurface = 11,
  Unclassified = 1
};

struct RoadSurvey {
  RoadParams params;
  Surface surface;            // the carriageway in the road frame (x across from the left kerb, y along)
  RigidTransform roadToWorld; // road frame → CRS coordinates in metres (a turn about z and a shift)
  double metresPerUnit = 1;   // CRS coordinates = roadToWorld · p / metresPerUnit
  // World coordinates split as origin + local (whole kilometres). Attributes: "intensity" (UInt16),
  // "classification" (UInt8, LasClass), "class" (Int32, CONTRACT.md), "distress" (Int32).
  PointCloud cloud;
  std::vector<DistressTruth> distresses; // positions in CRS coordinates (its unit), measures in metres
};
RoadSurvey makeRoad(const RoadParams& params = {});

// RoadParams' defaults with `units`, starting at Portland, Oregon (EPSG 2994, ft) or Albuquerque, New
// Mexico (EPSG 2903, US ft): easting, northing and elevation in that CRS's feet. Metre: the defaults.
RoadParams statePlaneRoad(LengthUnit units);

// `params` with the road drawn from params.seed (variety set): grade and vertical curve (±13 %),
// superelevation 0–6 %, noise 2–5 mm, spacing 5–20 mm, texture preset, kerbs or none, a wall or none, a
// verge with vegetation or a bare strip, distress, manhole and marking counts, azimuth, density
// variation. Length, width, units and the start are kept.
RoadParams drawRoad(const RoadParams& params);

// OGC WKT1 of "WGS 84 / UTM zone N" (north), with its EPSG authority.
std::string utmWkt(int zone);
// OGC WKT1 of an EPSG CRS, from GDAL's OGRSpatialReference::importFromEPSG (PROJ's database, offline).
std::string epsgWkt(int epsg);

enum class RoadFormat { Las, Ply };
// The truth document (schema "pavecloud.synth.road/1", see docs/synth.md), naming the files of `format`.
std::string roadTruthJson(const RoadSurvey& road, RoadFormat format = RoadFormat::Las);
// Writes DIR/road.las (LAS 1.4, point format 0, 0.1 mm scale, WKT; classification = LasClass) or
// DIR/road.ply (x y z float64 and every attribute), DIR/road_labels.ply (LABELS.ply of CONTRACT.md)
// and DIR/truth.json. Creates DIR.
void writeRoad(const RoadSurvey& road, const std::filesystem::path& dir, RoadFormat format = RoadFormat::Las);

// ---------------------------------------------------------------------------------------------
// A stitched lane section by another model (`synth section`): a z-up cloud of a lane, as a
// structured-light survey's stitched section, sampled from the surface directly

struct SectionParams {
  std::uint64_t seed = 1;
  double width = 3.75;                    // m, across the lane (x)
  double length = 2.0;                    // m, along it (y)
  double spacing = 0.001;                 // m, of the jittered sampling grid
  std::optional<double> noise{};          // m, σ of z; default 0.2 mm (variety: drawn 0.1–0.3 mm)
  std::optional<double> dropout{};        // fraction of points lost; default 2 % (variety: 0.5–5 %)
  std::optional<TexturePreset> texture{}; // default: dense (variety: drawn from all six)
  double textureCell = 0.001;             // m (the sampling spacing: finer texture would only alias)
  bool variety = false;                   // draw everything from the seed (else the fixed scene below)
  TruthParams truth;
};

// What a section draws. Without variety: 2 % cross fall, a 3 mm sag, two ruts of 3–15 mm, a pothole
// and a crack between the wheel paths, a manhole or a marking. With it, every value from the ranges in
// docs/synth.md.
struct SectionDraw {
  TexturePreset texture = TexturePreset::Dense;
  double crossFall = 0.02; // m/m
  bool crown = false;      // the cross fall both ways from the lane's middle
  double sag = 0.003;      // m
  double swell = 0;        // m, amplitude (drawSwell)
  double noise = 0.0002;   // m
  double dropout = 0.02;   // fraction
  double trackWidth = 1.8; // m, between the wheel paths' centres
  int ruts = 2;            // 0–2 (drawn; the placed ones are in the truth)
  int potholes = 1;        // 0–2
  int cracks = 1;          // 0–3
  bool manhole = false;    // round or square, ribbed, chequered or plain
  bool marking = false;    // 0.1–0.3 m wide, raised 0.5–3 mm, soft edges
  DistressRanges ranges;   // the distresses' sizes
};
SectionDraw drawSection(const SectionParams& params);

struct Section {
  SectionParams params;
  SectionDraw draw;
  Surface surface;                       // lane frame
  PointCloud cloud;                      // lane frame, z up, float32 values, row by row
  std::vector<PointClass> cls;           // per point
  std::vector<std::int32_t> distress;    // per point, 0 none
  std::vector<Feature> feature;          // per point
  std::vector<DistressTruth> distresses; // lane frame
};
// Samples Surface::sample at every node of a jittered grid (±0.4 spacing), a point lost with the
// dropout probability, z + σ noise: each node's draws from (seed, node), in parallel.
Section makeSection(const SectionParams& params = {});

// The truth document (schema "pavecloud.synth.section/1", see docs/synth.md).
std::string sectionTruthJson(const Section& section);
// Writes DIR/section.ply (float x y z), DIR/section_labels.ply (the same points: x y z, int class,
// int distress, uchar feature) and DIR/truth.json. Creates DIR.
void writeSection(const Section& section, const std::filesystem::path& dir);

// ---------------------------------------------------------------------------------------------
// Sensor (c): one small scan of a patch of road, as a real sensor writes it (`synth patch`)
//
// The scene frame: z up, metres, the patch's surface rectangle from (0, 0) (x, y as a lane's). Each
// sensor writes its own coordinates; Patch::sceneToCloud maps the scene into them.

enum class PatchSensor {
  Stereo, // a stereo height map: z-up grid, x = column·spacing, y = row·spacing, z − median; holes left out
  DepthCamera, // a hand-held depth camera: camera frame (z = range), every pixel, invalid ones (0, 0, 0)
  PhoneLidar,  // a phone's LiDAR scan as its app exports it: y up, unordered, LAS 1.2 with zero header bounds
  Organised    // an organised cloud (PCL, ZED, Kinect): camera frame, row-major, invalid pixels NaN
};
std::string_view patchSensorName(PatchSensor s);     // "stereo", "depth-camera", "phone-lidar", "organised"
PatchSensor parsePatchSensor(std::string_view name); // throws pave::Error on an unknown name

struct PatchParams {
  std::uint64_t seed = 1;
  PatchSensor sensor = PatchSensor::Stereo;
  std::optional<TexturePreset> texture{}; // default: drawn from all six
  std::optional<double> spacing{};        // m, default: drawn for the sensor
  std::optional<double> noise{};          // m, σ; default: drawn for the sensor
  TruthParams truth;                      // the integration lattice of the truth
};

// Everything a patch draws from its seed (every value is drawn, then overridden by PatchParams where
// given, so an override changes nothing else). Ranges per sensor: docs/synth.md.
struct PatchDraw {
  TexturePreset texture = TexturePreset::Dense;
  double fieldX = 1.0, fieldY = 0.6; // m, field of view on the road (cameras: at the camera height, untilted)
  double spacing = 0.002;            // m, between samples on the road (cameras: nominal, at the image centre)
  double noise = 0.001;              // m, σ: of the height (stereo, phone-lidar) or the range (cameras)
  double noiseCorrelation = 2;       // samples, σ of the noise's Gaussian autocorrelation
  double smoothing = 1;       // samples, σ of the sensor's window (stereo matching, depth filter, fusion)
  double swell = 0;           // m, amplitude of the swell (drawSwell)
  double sag = 0;             // m
  double crossFall = 0.02;    // m/m, along x (signed)
  double grade = 0;           // m/m, along y
  int potholes = 1;           // count drawn besides the big one (0–2; the placed ones are in the truth)
  bool bigPothole = false;    // a pothole of about half the frame, cut by its border
  bool crack = false;         // a crack across the patch
  bool depression = false;    // a shallow rut-like depression (3–15 mm) along y
  double potholeHoles = 0.2;  // fraction of a pothole's samples missing (occluded walls, dark floors)
  double edgeHoles = 0.02;    // fraction missing within edgeBand samples of the frame's border
  double edgeBand = 10;       // samples
  double randomHoles = 0.001; // fraction missing elsewhere
  double holeSize = 2;        // samples, mean radius of a hole (holes are clusters)
  double height = 0.5;        // m, cameras: above the road at the image centre
  double tilt = 0;            // rad, cameras: optical axis from the vertical; phone-lidar: scan's up from up
  double tiltAzimuth = 0;     // rad, direction of the tilt from +x toward +y
  double yaw = 0;             // rad, turn about the vertical (cameras: image axes; phone-lidar: scan axes)
  double outline = 4;         // phone-lidar: exponent n of the scan's outline |2x/fx|ⁿ + |2y/fy|ⁿ ≤ 1
  Eigen::Vector3d offset = Eigen::Vector3d::Zero(); // m, phone-lidar: the field's centre in the scan's frame
  int lasPointFormat = 0;                           // phone-lidar: 0 or 2 (RGB)
};
PatchDraw drawPatch(const PatchParams& params);

// A pinhole camera (depth-camera, organised): pixel (c, r) looks along ((c + 0.5 − cx)/f, (r + 0.5 − cy)/f,
// 1) in the camera frame (x along columns, y along rows, z along the optical axis toward the road).
struct PatchCamera {
  int columns = 0, rows = 0;                                 // pixels
  double f = 0, cx = 0, cy = 0;                              // px
  RigidTransform cameraToScene = RigidTransform::Identity(); // the camera's pose
};

struct PatchDistress {
  DistressTruth truth;     // the whole distress, scene frame (its volume: what filling it with sand gives)
  bool truncated = false;  // the footprint reaches beyond the field of view
  double areaInView = 0;   // m², of the footprint inside the field of view
  double volumeInView = 0; // m³
};

struct Patch {
  PatchParams params;
  PatchDraw draw;
  Surface surface;                                          // the scene
  RigidTransform sceneToCloud = RigidTransform::Identity(); // scene → the cloud's coordinates
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();            // the scene's +z in the cloud's coordinates
  PatchCamera camera;                                       // cameras only
  int columns = 0, rows = 0; // the sample grid (phone-lidar: before the outline)
  // As the sensor writes it, in its order: float32 values (phone-lidar: on the LAS 0.1 mm lattice);
  // invalid points included where the sensor writes them ((0, 0, 0), or NaN: not writable by writePly).
  // Attributes: stereo "truth_class" (UInt8, 0 road, 2 pothole); phone-lidar format 2 "red", "green", "blue".
  PointCloud cloud;
  std::vector<PointClass> cls;        // per point; NotRoad for an invalid point
  std::vector<std::int32_t> distress; // per point, 0 none
  std::vector<PatchDistress> distresses;
};
Patch makePatch(const PatchParams& params = {});

// The truth document (schema "pavecloud.synth.patch/1", see docs/synth.md).
std::string patchTruthJson(const Patch& patch);
// Writes DIR/patch.ply (stereo, depth-camera, organised) or DIR/patch.las (phone-lidar), DIR/truth.ply
// (the same points in the same order: x y z, int class, int distress) and DIR/truth.json. Creates DIR.
void writePatch(const Patch& patch, const std::filesystem::path& dir);

} // namespace pave::synth
