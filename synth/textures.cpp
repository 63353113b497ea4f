#include "synth/textures.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {
namespace {

double Clamp01(double x) { return std::clamp(x, 0.0, 1.0); }

// floor() without the libm call (baseline x86-64 has no rounding instruction); |x| < 2^62.
inline double FastFloor(double x) {
  const double t = static_cast<double>(static_cast<std::int64_t>(x));
  return t > x ? t - 1.0 : t;
}
double Mix(double a, double b, double t) { return a + (b - a) * t; }
double Smooth(double t) { return t * t * (3.0 - 2.0 * t); }

std::uint32_t Mix32(std::uint32_t h) {
  h ^= h >> 16;
  h *= 0x7feb352dU;
  h ^= h >> 15;
  h *= 0x846ca68bU;
  h ^= h >> 16;
  return h;
}

// Lattice hash: the coordinates are spread by odd multipliers and mixed once (good enough for
// value noise; no visible lattice artefacts).
double Hash3(std::int64_t x, std::int64_t y, std::int64_t z, std::uint32_t seed) {
  const std::uint32_t h = seed * 0x9E3779B1U + static_cast<std::uint32_t>(x) * 0x8da6b343U +
                          static_cast<std::uint32_t>(y) * 0xd8163841U + static_cast<std::uint32_t>(z) * 0xcb1ab31fU;
  return Mix32(h ^ (seed >> 7)) * (1.0 / 4294967296.0);
}

// Weight of a noise octave of frequency f [1/m] under footprint w [m]: 1 while the lattice is
// resolved (f w < 0.25), 0 beyond the Nyquist limit (f w > 0.5).
double OctaveFade(double frequency, double footprint) {
  return Clamp01(2.0 - 4.0 * frequency * footprint);
}

// Filtered fractal noise around 0 (roughly [-0.5, 0.5]); octaves above Nyquist fade to 0 (= mean).
double Fbm2(double x, double y, std::uint32_t seed, double f0, int octaves, double fp) {
  double sum = 0.0, amp = 1.0, norm = 0.0, f = f0;
  for (int o = 0; o < octaves; ++o, f *= 2.0, amp *= 0.55) {
    norm += amp;
    const double fade = OctaveFade(f, fp);
    if (fade <= 0.0) break;
    sum += amp * fade * (ValueNoise2(x * f, y * f, seed + 17U * o) - 0.5);
  }
  return sum / norm;
}

double Fbm3(const Eigen::Vector3d& p, std::uint32_t seed, double f0, int octaves, double fp) {
  double sum = 0.0, amp = 1.0, norm = 0.0, f = f0;
  for (int o = 0; o < octaves; ++o, f *= 2.0, amp *= 0.6) {
    norm += amp;
    const double fade = OctaveFade(f, fp);
    if (fade <= 0.0) break;
    sum += amp * fade * (ValueNoise3(p.x() * f, p.y() * f, p.z() * f, seed + 31U * o) - 0.5);
  }
  return sum / norm;
}

// Coverage of a thin line at distance `dist` (approximate, metres), half width hw, footprint fp.
double LineCoverage(double dist, double hw, double fp) {
  const double w = std::max(fp, 1e-3);
  return Clamp01((hw + 0.5 * w - dist) / w) * std::min(1.0, 2.0 * hw / w);
}

// A soft threshold of noise n at level c whose edge widens with the footprint (filtered step).
double Threshold(double n, double c, double frequency, double fp) {
  const double edge = 0.06 + 1.5 * frequency * fp;
  return Clamp01((n - c) / edge + 0.5);
}

// Coverage of the cell grid of windows on a facade face; also returns the frame coverage.
struct WindowGrid {
  double glass = 0.0;  // coverage by glass
  double frame = 0.0;  // coverage by the frame around it
  std::int64_t column = 0, row = 0;
};

WindowGrid Windows(const SurfacePoint& p, const FacadeLayout& layout, double fp) {
  const double floor_h = layout.floor_h_m, win_w = layout.window_w_m, spacing = layout.spacing_m;
  const double win_h = layout.window_h_m, sill = layout.sill_m;
  const int columns = layout.columns, floors = layout.floors;
  WindowGrid g;
  if (columns < 1 || floors < 1) return g;
  const double u = p.uv.x() + 0.5 * p.extent.x() - layout.margin_m, v = p.uv.y();
  const double gap = 0.5 * (spacing - win_w), frame = 0.09;
  const double cu = FilteredPulse(u - gap, spacing, win_w / spacing, fp) *
                    FilteredBox(u, 0.0, columns * spacing, fp);
  const double cv = FilteredPulse(v - sill, floor_h, win_h / floor_h, fp) *
                    FilteredBox(v, 0.0, floors * floor_h, fp);
  const double fu = FilteredPulse(u - gap + frame, spacing, (win_w + 2 * frame) / spacing, fp) *
                    FilteredBox(u, 0.0, columns * spacing, fp);
  const double fv = FilteredPulse(v - sill + frame, floor_h, (win_h + 2 * frame) / floor_h, fp) *
                    FilteredBox(v, 0.0, floors * floor_h, fp);
  // Mullion and transom split each window into panes (frame colour inside the glass).
  const double u_in = u - gap - FastFloor((u - gap) / spacing) * spacing;
  const double v_in = v - sill - FastFloor((v - sill) / floor_h) * floor_h;
  const double bars = std::max(FilteredBox(u_in, 0.5 * win_w - 0.04, 0.5 * win_w + 0.04, fp),
                               FilteredBox(v_in, 0.62 * win_h - 0.04, 0.62 * win_h + 0.04, fp));
  g.glass = cu * cv * (1.0 - bars);
  g.frame = std::max(0.0, fu * fv - g.glass);
  g.column = static_cast<std::int64_t>(FastFloor(u / spacing));
  g.row = static_cast<std::int64_t>(FastFloor(v / floor_h));
  return g;
}

double BrickWall(const SurfacePoint& p, double fp) {
  const double brick_w = 0.25, brick_h = 0.075, mortar = 0.012;
  const double u = p.uv.x(), v = p.uv.y();
  const std::int64_t row = static_cast<std::int64_t>(FastFloor(v / brick_h));
  const double shift = (row & 1) ? 0.5 * brick_w : 0.0;
  const std::int64_t col = static_cast<std::int64_t>(FastFloor((u + shift) / brick_w));
  const double detail = Clamp01(2.0 - 4.0 * fp / brick_h);  // per-brick tones fade out
  const double brick = p.tone * (1.0 + detail * 0.15 * (Hash01(col, row, p.seed) - 0.5));
  const double joints_h = FilteredPulse(v, brick_h, mortar / brick_h, fp);
  const double joints_v = detail * FilteredPulse(u + shift, brick_w, mortar / brick_w, fp) +
                          (1.0 - detail) * mortar / brick_w;
  const double mortar_cover = Clamp01(joints_h + joints_v - joints_h * joints_v);
  return Mix(brick, 0.75, mortar_cover) * (1.0 + 0.2 * Fbm2(u, v, p.seed + 5, 0.3, 3, fp));
}

// Plaster with weathering stains (soft-thresholded noise) and a cornice band at every floor.
double Plaster(const SurfacePoint& p, double floor_h, double fp) {
  const double u = p.uv.x(), v = p.uv.y();
  double wall = p.tone * (1.0 + 0.12 * Fbm2(u, v, p.seed, 0.4, 5, fp));
  const double f = 2.5, fade = OctaveFade(f, fp);  // stains of about 40 cm
  const double stains = Threshold(ValueNoise2(u * f, v * f * 0.6, p.seed + 5), 0.74, f, fp);
  wall *= 1.0 - 0.2 * (fade * stains + (1.0 - fade) * 0.2);
  const double cornice = FilteredPulse(v + 0.1, floor_h, 0.18 / floor_h, fp) * FilteredBox(v, 1.0, p.extent.y() - 0.5, fp);
  return Mix(wall, p.tone > 0.6 ? 0.45 : 0.9, 0.6 * cornice);
}

double Facade(const SurfacePoint& p, double fp) {
  if (p.face >= 4) return 0.22 * (1.0 + 0.4 * Fbm2(p.uv.x(), p.uv.y(), p.seed, 0.5, 5, fp));
  const FacadeLayout layout = FacadeLayoutOf(p.seed, p.extent.x(), p.extent.y());
  double wall = p.material == Material::kBrick ? BrickWall(p, fp) : Plaster(p, layout.floor_h_m, fp);
  wall *= 1.0 - 0.35 * FilteredBox(p.uv.y(), 0.0, 0.6, fp);  // darker plinth
  const WindowGrid g = Windows(p, layout, fp);
  // Each window its own darkness; some have light blinds drawn down part of the way.
  const double blind = Hash01(g.column, g.row, p.seed + 98) < 0.3 ? 0.55 : 0.0;
  const double v_in = p.uv.y() - 0.9 - FastFloor((p.uv.y() - 0.9) / 3.0) * 3.0;
  const double per_window = Mix(0.04 + 0.25 * Hash01(g.column, g.row, p.seed + 99), blind,
                                blind > 0.0 ? FilteredBox(v_in, 0.9, 1.6, fp) : 0.0);
  const double glass = Mix(per_window, 0.16, Clamp01(fp / 1.5));
  const double frame_tone = p.tone > 0.5 ? 0.35 : 0.85;
  return Mix(Mix(wall, frame_tone, g.frame), glass, g.glass);
}

double PaintCoverage(const SurfacePoint& p, const RoadProfile& profile, double fp) {
  double paint = 0.0;
  for (const LaneLine& line : profile.lines) {
    double c = FilteredBox(p.uv.y(), line.d_m - 0.5 * line.width_m, line.d_m + 0.5 * line.width_m, fp);
    if (c <= 0.0) continue;
    if (line.dash_m > 0.0) c *= FilteredPulse(p.uv.x(), line.period_m, line.dash_m / line.period_m, fp);
    paint = std::max(paint, c);
  }
  return paint;
}

// Coverage by dark tar-filled cracks: the iso-lines n = 0.5 of noise at three frequencies [1/m]
// under one shared warp, a network of lines 7 cm wide; KITTI 00's grey road draws most of its
// corners from such.
double Cracks(const SurfacePoint& p, double fp) {
  const double x = p.local.x(), y = p.local.y();
  const double warp = 0.6 * (ValueNoise2(x * 3.6, y * 3.6, p.seed + 4) - 0.5);
  double cover = 0.0;
  for (double f : {0.3, 0.9, 2.2}) {
    const double n = ValueNoise2(x * f + warp, y * f - warp, p.seed + 5 + static_cast<std::uint32_t>(10 * f));
    cover = std::max(cover, LineCoverage(std::abs(n - 0.5) / (1.2 * f), 0.035, fp));
  }
  return cover;
}

// Low-contrast asphalt (broad tone, faint grain, few dark stones), darker repair patches, dark
// cracks and paint: KITTI's road is smooth grey whose corners lie on cracks, tar and shadows.
double Asphalt(const SurfacePoint& p, const RoadProfile& profile, double fp) {
  const double x = p.local.x(), y = p.local.y();
  double a = p.tone * (1.0 + 0.3 * Fbm2(x, y, p.seed, 0.08, 2, fp) + 0.4 * Fbm2(x, y, p.seed + 1, 0.7, 4, fp) +
                      0.35 * Fbm2(x, y, p.seed + 7, 3.0, 3, fp));
  // Repair patches: darker rectangles of fresh asphalt.
  const double px = FastFloor(x / 7.0), py = FastFloor(y / 5.0);
  if (Hash01(static_cast<std::int64_t>(px), static_cast<std::int64_t>(py), p.seed + 6) < 0.12) {
    a *= 1.0 - 0.3 * FilteredBox(x - 7.0 * px, 1.0, 5.5, fp) * FilteredBox(y - 5.0 * py, 1.0, 3.5, fp);
  }
  // Aggregate: sparse dark stones of a few centimetres.
  for (double f : {5.0, 16.0, 40.0}) {
    const double fade = OctaveFade(f, fp);
    if (fade <= 0.0) break;
    const double stones = ValueNoise2(x * f, y * f, p.seed + 2 + static_cast<std::uint32_t>(f));
    a *= 1.0 - 0.5 * fade * Threshold(stones, 0.75, f, fp);
  }
  a = Mix(a, 0.05, 0.85 * Cracks(p, fp));
  return Mix(a, 0.75, PaintCoverage(p, profile, fp));
}

double Sidewalk(const SurfacePoint& p, double fp) {
  const double s = p.uv.x(), d = std::abs(p.uv.y());
  const double slab = 0.5;
  const std::int64_t i = static_cast<std::int64_t>(FastFloor(s / slab));
  const std::int64_t j = static_cast<std::int64_t>(FastFloor(d / slab));
  const double detail = Clamp01(2.0 - 4.0 * fp / slab);
  double tone = p.tone * (1.0 + detail * 0.25 * (Hash01(i, j, p.seed) - 0.5));
  tone *= 1.0 + 0.25 * Fbm2(p.local.x(), p.local.y(), p.seed + 2, 1.0, 4, fp);
  const double joints = Clamp01(FilteredPulse(s, slab, 0.02 / slab, fp) + FilteredPulse(d, slab, 0.02 / slab, fp));
  return Mix(tone, 0.08, 0.6 * joints);
}

// Granite curb stones 1 m long, on the curb's top band (uv = (s, d)) and down its face
// (uv = (s, height)), so the joints of both line up.
double Curb(const SurfacePoint& p, double fp) {
  const double s = p.uv.x(), length = 1.0;
  const double detail = Clamp01(2.0 - 4.0 * fp / length);  // per-stone tones fade out
  const auto stone = static_cast<std::int64_t>(FastFloor(s / length));
  double tone = p.tone * (1.0 + detail * 0.3 * (Hash01(stone, 0, p.seed + 4) - 0.5));
  tone *= 1.0 + 0.25 * Fbm2(s, p.uv.y(), p.seed + 3, 2.0, 4, fp);
  return Mix(tone, 0.1, 0.8 * FilteredPulse(s, length, 0.01 / length, fp));
}

double Grass(const SurfacePoint& p, double fp) {
  const double x = p.local.x(), y = p.local.y();
  const double dirt = Smooth(Clamp01((ValueNoise2(x * 0.1, y * 0.1, p.seed + 8) - 0.6) * 5.0));
  const double g = p.tone * (1.0 + 0.6 * Fbm2(x, y, p.seed, 0.5, 6, fp));
  return Mix(g, 0.35 * (1.0 + 0.4 * Fbm2(x, y, p.seed + 9, 1.0, 5, fp)), dirt);
}

double Foliage(const SurfacePoint& p, double fp, double time_s) {
  // Clusters of leaves (thresholded noise, bright) with dark gaps; the leaf pattern drifts a
  // little with time (flutter), so vegetation corners are less stable than those on facades.
  const Eigen::Vector3d& q = p.local;
  const double clusters = Fbm3(q, p.seed, 1.2, 2, fp);
  double leaves = 1.0;
  for (double f : {5.0, 14.0}) {
    const double n = ValueNoise3(q.x() * f, q.y() * f, q.z() * f + 0.6 * time_s, p.seed + 7 + static_cast<std::uint32_t>(f));
    leaves *= Mix(0.7, 0.25 + Threshold(n, 0.42, f, fp), OctaveFade(f, fp));
  }
  return Clamp01(p.tone * (0.25 + 2.2 * leaves) * (1.0 + 1.5 * clusters));
}

// Car paint; a door seam on the sides, a licence plate on a bumper's face (a front or back face
// under 0.5 m high), tail lights on a taller back (a van's), a door seam on a van's rear doors.
double CarBody(const SurfacePoint& p, double fp) {
  double a = p.tone * (1.0 + 0.05 * Fbm2(p.uv.x(), p.uv.y(), p.seed, 2.0, 2, fp));
  if (p.face == 2 || p.face == 3) return Mix(a, 0.05, LineCoverage(std::abs(p.uv.x() - 0.1), 0.01, fp));
  if (p.face > 1) return a;
  const double h = p.extent.y();
  if (h < 0.5) {
    const double plate = FilteredBox(p.uv.x(), -0.26, 0.26, fp) * FilteredBox(p.uv.y(), 0.5 * h - 0.055, 0.5 * h + 0.055, fp);
    return Mix(Mix(a, 0.12, 0.7), 0.85, plate);  // bumpers are darker than the paint
  }
  const double lights = FilteredBox(std::abs(p.uv.x()), 0.5 * p.extent.x() - 0.3, 0.5 * p.extent.x() - 0.06, fp) *
                        FilteredBox(p.uv.y(), h - 0.3, h - 0.1, fp);
  return Mix(Mix(a, 0.05, LineCoverage(std::abs(p.uv.x()), 0.01, fp)), 0.6, lights);
}

// Side windows of a cabin box: glass between pillars at both ends and in the middle, the roof in
// the body's colour.
double CarGlass(const SurfacePoint& p, double fp) {
  if (p.face >= 4) return p.tone;
  const double pillars = 1.0 - FilteredBox(p.uv.x(), -0.5 * p.extent.x() + 0.12, 0.5 * p.extent.x() - 0.12, fp) +
                         FilteredBox(p.uv.x(), -0.06, 0.06, fp);
  const double glass = 0.07 + 0.05 * (ValueNoise2(p.uv.x() * 1.5, p.uv.y() * 3.0, p.seed) - 0.5);
  return Mix(glass, p.tone, Clamp01(pillars + FilteredBox(p.uv.y(), p.extent.y() - 0.08, p.extent.y(), fp)));
}

// A car's glass cabin, the upper half of an ellipsoid (forward +x): wind screen, side windows and
// rear window between the A-, B- and C-pillars at 0.62, -0.05 and -0.7 of its half length.
double CarCabin(const SurfacePoint& p, double fp) {
  const double radius = p.extent.x() / (2.0 * M_PI), x = p.local.x();
  double pillar = 0.0;
  for (double at : {0.62, -0.05, -0.7}) pillar = std::max(pillar, FilteredBox(x, at * radius - 0.06, at * radius + 0.06, fp));
  const double glass = 0.06 + 0.05 * (ValueNoise2(p.uv.x() * 1.5, p.uv.y() * 3.0, p.seed) - 0.5);
  return Mix(glass, p.tone, pillar);
}

// A wheel disc (an ellipsoid flat along its y): black rubber around a grey rim.
double Tyre(const SurfacePoint& p, double fp) {
  const double radius = p.extent.x() / (2.0 * M_PI);
  const double r = std::hypot(p.local.x(), p.local.z());
  return Mix(0.04, p.tone, FilteredBox(r, 0.0, 0.62 * radius, fp));
}

// The face of a box in front of a ground floor: a shop front (a fascia over windows with piers, a
// door) if wider than 2.5 m, else a door in its frame.
double ShopFront(const SurfacePoint& p, double fp) {
  if (p.face > 1) return p.tone;
  const double u = p.uv.x() + 0.5 * p.extent.x(), v = p.uv.y(), w = p.extent.x(), h = p.extent.y();
  if (w < 2.5) {
    const double door = FilteredBox(u, 0.2, w - 0.2, fp) * FilteredBox(v, 0.0, h - 0.25, fp);
    return Mix(p.tone, 0.1 + 0.15 * Hash01(0, 0, p.seed), door);
  }
  const double fascia = FilteredBox(v, h - 0.8, h - 0.15, fp);
  const double bay = 1.6 + 1.0 * Hash01(1, 0, p.seed);
  const double door_u = 0.6 + (w - 2.2) * Hash01(2, 0, p.seed);
  const double door = FilteredBox(u, door_u, door_u + 1.0, fp) * FilteredBox(v, 0.0, 2.3, fp);
  const double window = (1.0 - FilteredPulse(u, bay, 0.12 / bay, fp)) * FilteredBox(u, 0.3, w - 0.3, fp) *
                        FilteredBox(v, 0.5, h - 0.95, fp);
  const double inside = 0.08 + 0.2 * ValueNoise2(u * 0.8, v * 0.8, p.seed);  // goods behind the glass
  const double sign = Mix(0.15, 0.85, Hash01(3, 0, p.seed));
  return Mix(Mix(Mix(p.tone, inside, window), 0.06, door), sign, fascia);
}

// Sign plates face +x (their back, -x, is grey): a ring (prohibition), a filled disc
// (mandatory), a square turned by 45 deg (priority) or a bordered rectangle (information), by seed.
double Sign(const SurfacePoint& p, double fp) {
  if (p.face != 0) return 0.4;
  const double x = p.uv.x(), y = p.uv.y() - 0.5 * p.extent.y();
  const double hw = 0.5 * p.extent.x(), hh = 0.5 * p.extent.y(), r = std::hypot(x, y);
  const double rim = std::min(hw, hh);
  const double symbol = FilteredBox(x, -0.3 * rim, 0.3 * rim, fp) * FilteredBox(y, -0.1 * rim, 0.1 * rim, fp);
  switch (static_cast<int>(4.0 * Hash01(5, 0, p.seed))) {
    case 0: return Mix(Mix(0.85, 0.25, FilteredBox(r, 0.72 * rim, 0.95 * rim, fp)), 0.1, symbol);
    case 1: return Mix(Mix(0.85, 0.2, FilteredBox(r, 0.0, 0.95 * rim, fp)), 0.9, symbol);
    case 2: {
      const double diamond = std::abs(x) + std::abs(y);
      return Mix(Mix(0.85, 0.1, FilteredBox(diamond, 0.96 * rim, 1.0 * rim, fp)), 0.7, FilteredBox(diamond, 0.0, 0.6 * rim, fp));
    }
    default: {
      const double inner = FilteredBox(std::abs(x), 0.0, hw - 0.05, fp) * FilteredBox(std::abs(y), 0.0, hh - 0.05, fp);
      return Mix(0.85, 0.3, inner * (1.0 - 0.6 * symbol));
    }
  }
}

double Albedo(const SurfacePoint& p, const RoadProfile& profile, double fp, double time_s) {
  const double u = p.uv.x(), v = p.uv.y();
  switch (p.material) {
    case Material::kSky: return 1.0;
    case Material::kAsphalt: return Asphalt(p, profile, fp);
    case Material::kSidewalk: return Sidewalk(p, fp);
    case Material::kCurb: return Curb(p, fp);
    case Material::kGrass: return Grass(p, fp);
    case Material::kPlaster:
    case Material::kBrick: return Facade(p, fp);
    case Material::kRoof: return 0.2 * (1.0 + 0.3 * Fbm2(u, v, p.seed, 0.5, 5, fp));
    case Material::kConcrete:
      return Mix(p.tone * (1.0 + 0.3 * Fbm2(u, v, p.seed, 0.5, 6, fp)), 0.15, FilteredPulse(u, 3.0, 0.02, fp));
    case Material::kMetal: return p.tone * (1.0 + 0.3 * (FilteredPulse(v, 0.12, 0.5, fp) - 0.5));
    case Material::kSign: return Sign(p, fp);
    case Material::kFoliage: return Foliage(p, fp, time_s);
    case Material::kBark: return p.tone * (1.0 + 0.5 * Fbm2(u * 4.0, v, p.seed, 1.0, 4, fp));
    case Material::kCarBody: return CarBody(p, fp);
    case Material::kCarGlass: return CarGlass(p, fp);
    case Material::kCarCabin: return CarCabin(p, fp);
    case Material::kTyre: return Tyre(p, fp);
    case Material::kCloth: return p.tone * (1.0 + 0.3 * Fbm2(u, v, p.seed, 3.0, 3, fp));
    case Material::kWood: return Mix(p.tone, 0.05, 1.0 - FilteredPulse(u, 0.16, 0.75, fp));
    case Material::kShopFront: return ShopFront(p, fp);
  }
  return 0.5;
}

double BaseReflectance(Material m) {
  switch (m) {
    case Material::kSky: return 0.0;
    case Material::kAsphalt: return 0.22;
    case Material::kSidewalk: return 0.3;
    case Material::kCurb: return 0.35;
    case Material::kGrass: return 0.4;
    case Material::kPlaster: return 0.35;
    case Material::kBrick: return 0.3;
    case Material::kRoof: return 0.2;
    case Material::kConcrete: return 0.3;
    case Material::kMetal: return 0.5;
    case Material::kSign: return 0.95;
    case Material::kFoliage: return 0.38;
    case Material::kBark: return 0.28;
    case Material::kCarBody: return 0.15;
    case Material::kCarGlass: return 0.05;
    case Material::kCarCabin: return 0.05;
    case Material::kTyre: return 0.1;
    case Material::kCloth: return 0.25;
    case Material::kWood: return 0.3;
    case Material::kShopFront: return 0.2;
  }
  return 0.3;
}

}  // namespace

double Hash01(std::int64_t x, std::int64_t y, std::uint32_t seed) { return Hash3(x, y, 0, seed); }

FacadeLayout FacadeLayoutOf(std::uint32_t seed, double width_m, double height_m) {
  FacadeLayout f;
  f.floor_h_m = 2.8 + 0.6 * Hash01(seed, 1, 7);
  f.window_w_m = 0.9 + 0.7 * Hash01(seed, 2, 7);
  f.spacing_m = f.window_w_m + 0.9 + 1.6 * Hash01(seed, 3, 7);
  f.window_h_m = 1.2 + 0.4 * Hash01(seed, 4, 7);
  f.columns = static_cast<int>((width_m - 1.0) / f.spacing_m);
  f.floors = static_cast<int>((height_m - 0.8) / f.floor_h_m);
  f.margin_m = 0.5 * (width_m - f.columns * f.spacing_m);
  return f;
}

double ValueNoise2(double x, double y, std::uint32_t seed) {
  const double fx = FastFloor(x), fy = FastFloor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = Smooth(x - fx), ty = Smooth(y - fy);
  const double a = Hash3(ix, iy, 0, seed), b = Hash3(ix + 1, iy, 0, seed);
  const double c = Hash3(ix, iy + 1, 0, seed), d = Hash3(ix + 1, iy + 1, 0, seed);
  return Mix(Mix(a, b, tx), Mix(c, d, tx), ty);
}

double ValueNoise3(double x, double y, double z, std::uint32_t seed) {
  const double fx = FastFloor(x), fy = FastFloor(y), fz = FastFloor(z);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const double tx = Smooth(x - fx), ty = Smooth(y - fy), tz = Smooth(z - fz);
  double layer[2];
  for (int k = 0; k < 2; ++k) {
    const double a = Hash3(ix, iy, iz + k, seed), b = Hash3(ix + 1, iy, iz + k, seed);
    const double c = Hash3(ix, iy + 1, iz + k, seed), d = Hash3(ix + 1, iy + 1, iz + k, seed);
    layer[k] = Mix(Mix(a, b, tx), Mix(c, d, tx), ty);
  }
  return Mix(layer[0], layer[1], tz);
}

double FilteredPulse(double x, double period, double duty, double w) {
  const double on = duty * period;
  if (w < 1e-6 * period) {
    const double f = x - FastFloor(x / period) * period;
    return f < on ? 1.0 : 0.0;
  }
  // Integral of the pulse train from 0 to x (exact box filter = difference of integrals).
  auto integral = [&](double t) {
    const double k = FastFloor(t / period);
    return k * on + std::min(t - k * period, on);
  };
  return Clamp01((integral(x + 0.5 * w) - integral(x - 0.5 * w)) / w);
}

double FilteredBox(double x, double a, double b, double w) {
  if (w < 1e-9) return (x >= a && x < b) ? 1.0 : 0.0;
  const double lo = std::max(a, x - 0.5 * w), hi = std::min(b, x + 0.5 * w);
  return Clamp01((hi - lo) / w);
}

double ShadeAlbedo(const SurfacePoint& point, const RoadProfile& profile, double footprint_m,
                   double time_s) {
  return Clamp01(Albedo(point, profile, footprint_m, time_s));
}

ShadeSample Shade(const SurfacePoint& point, const RoadProfile& profile, double footprint_m,
                  double time_s) {
  ShadeSample out;
  out.albedo = ShadeAlbedo(point, profile, footprint_m, time_s);
  // LIDAR intensity follows the material, brighter where paint or bright texture is.
  out.reflectance = Clamp01(BaseReflectance(point.material) * (0.7 + 0.6 * out.albedo));
  if (point.material == Material::kAsphalt) {
    out.reflectance = Mix(out.reflectance, 0.7, PaintCoverage(point, profile, footprint_m));
  }
  return out;
}

}  // namespace galimo::synth
