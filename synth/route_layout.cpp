#include "synth/route_layout.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace galimo::synth {
namespace {

double WrapPi(double a) { return std::remainder(a, 2.0 * M_PI); }

Eigen::Vector2d LeftOf(const Eigen::Vector2d& forward) { return {-forward.y(), forward.x()}; }

// The polyline the road is fitted to, one sample every step_m, lead-in and lead-out included.
struct Centreline {
  std::vector<Eigen::Vector2d> ego;     // ego ground point
  std::vector<Eigen::Vector2d> centre;  // road centre
  std::vector<double> z;                // ground height
  std::vector<Scenario> kind;
  std::vector<double> lane_m;           // ego's offset from the centre, left positive
  std::vector<bool> revisit;
  int first_frame_sample = 0;           // sample of frame 0
};

std::vector<double> TrackLengths(const std::vector<Eigen::Vector3d>& ground) {
  std::vector<double> s(ground.size(), 0.0);
  for (size_t i = 1; i < ground.size(); ++i) {
    s[i] = s[i - 1] + (ground[i] - ground[i - 1]).head<2>().norm();
  }
  return s;
}

// Scene kind of each frame from the speed and the turning rate around it (+- window_s).
std::vector<Scenario> FrameKinds(const std::vector<Eigen::Isometry3d>& T_world_velo,
                                 const std::vector<double>& times_s, const std::vector<double>& track_s,
                                 const RouteLayoutOptions& o) {
  std::vector<Scenario> kinds(times_s.size());
  for (size_t i = 0; i < times_s.size(); ++i) {
    const size_t a = std::lower_bound(times_s.begin(), times_s.end(), times_s[i] - o.window_s) - times_s.begin();
    size_t b = std::upper_bound(times_s.begin(), times_s.end(), times_s[i] + o.window_s) - times_s.begin();
    b = std::max(std::min(b, times_s.size()) - 1, std::min(a + 1, times_s.size() - 1));
    const double dt = times_s[b] - times_s[a], ds = track_s[b] - track_s[a];
    const double speed = dt > 0.0 ? ds / dt : 0.0;
    auto yaw = [&](size_t k) {
      const Eigen::Vector3d x = T_world_velo[k].linear().col(0);
      return std::atan2(x.y(), x.x());
    };
    const double turn = ds > 1.0 ? std::abs(WrapPi(yaw(b) - yaw(a))) / ds : 0.0;
    kinds[i] = speed > o.highway_speed_mps && turn < o.highway_curvature_per_m ? Scenario::kHighway
               : speed > o.urban_speed_mps ? Scenario::kUrban : Scenario::kSuburban;
  }
  return kinds;
}

// Runs of one kind shorter than min_samples take the kind of the run before (the first: after).
void JoinShortRuns(std::vector<Scenario>* kinds, int min_samples) {
  std::vector<std::pair<size_t, size_t>> runs;  // [begin, end)
  for (size_t i = 0; i < kinds->size(); ++i) {
    if (i == 0 || (*kinds)[i] != (*kinds)[i - 1]) runs.push_back({i, i});
    runs.back().second = i + 1;
  }
  if (runs.size() < 2) return;
  for (size_t r = 0; r < runs.size(); ++r) {
    if (static_cast<int>(runs[r].second - runs[r].first) >= min_samples) continue;
    const Scenario to = r > 0 ? (*kinds)[runs[r].first - 1] : (*kinds)[runs[1].first];
    std::fill(kinds->begin() + runs[r].first, kinds->begin() + runs[r].second, to);
  }
}

// Marks the samples whose centre lies near the centre of a sample gap_m or more before it.
std::vector<bool> Revisits(const std::vector<Eigen::Vector2d>& centre, double step_m, const RouteLayoutOptions& o) {
  const double cell = o.revisit_radius_m;
  auto key = [&](long x, long y) { return (x << 32) ^ (y & 0xffffffffL); };
  std::unordered_map<long, std::vector<int>> grid;
  std::vector<bool> revisit(centre.size(), false);
  const int gap = static_cast<int>(std::ceil(o.revisit_gap_m / step_m));
  for (int j = 0; j < static_cast<int>(centre.size()); ++j) {
    const long cx = static_cast<long>(std::floor(centre[j].x() / cell));
    const long cy = static_cast<long>(std::floor(centre[j].y() / cell));
    if (j >= gap) {  // the sample gap behind becomes searchable
      const int k = j - gap;
      grid[key(static_cast<long>(std::floor(centre[k].x() / cell)), static_cast<long>(std::floor(centre[k].y() / cell)))].push_back(k);
    }
    for (long y = cy - 1; y <= cy + 1 && !revisit[j]; ++y) {
      for (long x = cx - 1; x <= cx + 1 && !revisit[j]; ++x) {
        const auto it = grid.find(key(x, y));
        if (it == grid.end()) continue;
        for (int k : it->second) {
          if ((centre[k] - centre[j]).norm() < o.revisit_radius_m) {
            revisit[j] = true;
            break;
          }
        }
      }
    }
  }
  return revisit;
}

// Box average of the lane offsets over +- blend samples (smooth changes of kind).
std::vector<double> BlendLanes(const std::vector<Scenario>& kinds, int blend) {
  std::vector<double> raw(kinds.size()), out(kinds.size());
  for (size_t i = 0; i < kinds.size(); ++i) raw[i] = ScenarioMotion(kinds[i]).lane_offset_m;
  const int n = static_cast<int>(raw.size());
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int k = i - blend; k <= i + blend; ++k) sum += raw[std::clamp(k, 0, n - 1)];
    out[i] = sum / (2 * blend + 1);
  }
  return out;
}

// The ground track resampled every step_m, with its kinds; then the lead-in and lead-out, straight
// along the track's first and last direction.
Centreline Resample(const std::vector<Eigen::Vector3d>& ground, const std::vector<double>& track_s,
                    const std::vector<Scenario>& frame_kinds, const Eigen::Vector2d& forward0,
                    const Eigen::Vector2d& forward1, const RouteLayoutOptions& o) {
  Centreline c;
  const int n = static_cast<int>(std::floor(track_s.back() / o.step_m)) + 1;
  size_t k = 0;
  for (int j = 0; j < n; ++j) {
    const double s = j * o.step_m;
    while (k + 2 < track_s.size() && track_s[k + 1] <= s) ++k;
    const double ds = track_s[k + 1] - track_s[k];
    const double f = ds > 0.0 ? std::clamp((s - track_s[k]) / ds, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d p = ground[k] + f * (ground[k + 1] - ground[k]);
    c.ego.push_back(p.head<2>());
    c.z.push_back(p.z());
    c.kind.push_back(frame_kinds[f < 0.5 ? k : k + 1]);
  }
  const int lead_in = static_cast<int>(std::lround(o.lead_in_m / o.step_m));
  const int lead_out = static_cast<int>(std::lround(o.lead_out_m / o.step_m));
  auto extend = [&](int count, const Eigen::Vector2d& from, const Eigen::Vector2d& dir, double z, Scenario kind) {
    std::vector<Eigen::Vector2d> points;
    for (int i = 1; i <= count; ++i) points.push_back(from + i * o.step_m * dir);
    return std::make_tuple(points, std::vector<double>(count, z), std::vector<Scenario>(count, kind));
  };
  auto [in_p, in_z, in_k] = extend(lead_in, c.ego.front(), -forward0, c.z.front(), c.kind.front());
  auto [out_p, out_z, out_k] = extend(lead_out, c.ego.back(), forward1, c.z.back(), c.kind.back());
  c.ego.insert(c.ego.begin(), in_p.rbegin(), in_p.rend());
  c.z.insert(c.z.begin(), in_z.begin(), in_z.end());
  c.kind.insert(c.kind.begin(), in_k.begin(), in_k.end());
  c.ego.insert(c.ego.end(), out_p.begin(), out_p.end());
  c.z.insert(c.z.end(), out_z.begin(), out_z.end());
  c.kind.insert(c.kind.end(), out_k.begin(), out_k.end());
  c.first_frame_sample = lead_in;
  return c;
}

// The road centre: the ego's ground point moved by minus its lane offset along the track's left.
void PlaceCentre(Centreline* c, const RouteLayoutOptions& o) {
  JoinShortRuns(&c->kind, static_cast<int>(o.min_stretch_m / o.step_m));
  c->lane_m = BlendLanes(c->kind, static_cast<int>(o.blend_m / o.step_m));
  const int n = static_cast<int>(c->ego.size());
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector2d forward = (c->ego[std::min(j + 1, n - 1)] - c->ego[std::max(j - 1, 0)]).normalized();
    c->centre.push_back(c->ego[j] - c->lane_m[j] * LeftOf(forward));
  }
  c->revisit = Revisits(c->centre, o.step_m, o);
}

// The arc (or line) leaving p along the unit tangent t that ends at q.
RoadSegment ArcTo(const Eigen::Vector2d& p, const Eigen::Vector2d& t, const Eigen::Vector2d& q) {
  RoadSegment seg;
  seg.start = p;
  seg.heading_rad = std::atan2(t.y(), t.x());
  const Eigen::Vector2d c = q - p;
  const double chord = c.norm();
  // The chord leaves at angle phi to the tangent: curvature 2 sin(phi) / chord, turn 2 phi.
  const double phi = std::atan2(t.x() * c.y() - t.y() * c.x(), t.dot(c));
  seg.curvature_per_m = 2.0 * std::sin(phi) / chord;
  seg.length_m = std::abs(phi) < 1e-9 ? chord : 2.0 * phi / seg.curvature_per_m;
  if (std::abs(seg.curvature_per_m) < 1e-9) seg.curvature_per_m = 0.0;
  return seg;
}

// The biarc from (p0, tangent t0) to (p1, tangent t1) with equal tangent lengths d (Bolton 1975;
// Meek and Walton, "Approximating smooth planar curves by arc splines", 1995): two arcs that meet
// at the mean of p0 + d t0 and p1 - d t1, G1 at both ends. Empty if there is none.
std::vector<RoadSegment> Biarc(const Eigen::Vector2d& p0, const Eigen::Vector2d& t0, const Eigen::Vector2d& p1,
                               const Eigen::Vector2d& t1) {
  const Eigen::Vector2d v = p1 - p0, t = t0 + t1;
  const double a = 2.0 * (1.0 - t0.dot(t1)), b = v.dot(t);
  const double d = a < 1e-12 ? (std::abs(v.dot(t1)) > 1e-12 ? v.dot(v) / (4.0 * v.dot(t1)) : -1.0)
                             : (-b + std::sqrt(b * b + a * v.dot(v))) / a;
  if (!(d > 0.0) || !std::isfinite(d)) return {};
  const Eigen::Vector2d joint = 0.5 * (p0 + d * t0 + p1 - d * t1);
  const RoadSegment first = ArcTo(p0, t0, joint);
  const RoadPose middle = SegmentPointAt(first, first.length_m);
  const RoadSegment second = ArcTo(middle.position, {std::cos(middle.heading_rad), std::sin(middle.heading_rad)}, p1);
  return {first, second};
}

bool Within(const std::vector<RoadSegment>& arcs, const std::vector<Eigen::Vector2d>& points, int i, int j, double tol) {
  const SegmentGeometry g0(arcs[0]), g1(arcs[1]);
  for (int k = i; k <= j; ++k) {
    const double d = std::min(ProjectOntoSegment(arcs[0], g0, points[k]).distance_m,
                              ProjectOntoSegment(arcs[1], g1, points[k]).distance_m);
    if (d > tol) return false;
  }
  return true;
}

// Unit tangents of the centre line, by central differences over +- 3 samples.
std::vector<Eigen::Vector2d> Tangents(const std::vector<Eigen::Vector2d>& centre) {
  const int n = static_cast<int>(centre.size());
  std::vector<Eigen::Vector2d> tangents;
  for (int k = 0; k < n; ++k) tangents.push_back((centre[std::min(k + 3, n - 1)] - centre[std::max(k - 3, 0)]).normalized());
  return tangents;
}

// Greedy chain of biarcs: from the end of the last one, the longest span of samples whose biarc
// (end points and tangents of the centre line) stays within tolerance of every sample it spans; no
// span crosses a change of kind or of revisit. The chain is G1: each biarc leaves along the tangent
// the last one ended with. first_sample[m]: the sample where segment m starts.
std::vector<RoadSegment> FitChain(const Centreline& c, const RouteLayoutOptions& o, std::vector<int>* first_sample) {
  const int n = static_cast<int>(c.centre.size());
  const int max_span = std::max(2, static_cast<int>(o.max_segment_m / o.step_m));
  const std::vector<Eigen::Vector2d> tangents = Tangents(c.centre);
  std::vector<RoadSegment> segments;
  Eigen::Vector2d start = c.centre.front(), heading = tangents.front();
  double s0 = 0.0;
  for (int i = 0; i < n - 1;) {
    int limit = std::min(n - 1, i + max_span);
    for (int k = i + 1; k < limit; ++k) {
      if (c.kind[k] != c.kind[k + 1] || c.revisit[k] != c.revisit[k + 1]) limit = k;
    }
    int end = i + 1;
    std::vector<RoadSegment> best = Biarc(start, heading, c.centre[i + 1], tangents[i + 1]);
    if (best.empty()) best = {ArcTo(start, heading, c.centre[i + 1])};
    for (int j = i + 2; j <= limit; ++j) {
      const std::vector<RoadSegment> arcs = Biarc(start, heading, c.centre[j], tangents[j]);
      if (arcs.empty() || !Within(arcs, c.centre, i, j, o.fit_tolerance_m)) break;
      best = arcs;
      end = j;
    }
    // The second arc starts at the first sample nearer to it than to the first.
    int split = end;
    for (int k = i; best.size() == 2 && k < end && split == end; ++k) {
      if (ProjectOntoSegment(best[1], c.centre[k]).distance_m < ProjectOntoSegment(best[0], c.centre[k]).distance_m) split = k;
    }
    for (size_t a = 0; a < best.size(); ++a) {
      best[a].s0_m = s0;
      s0 += best[a].length_m;
      segments.push_back(best[a]);
      first_sample->push_back(a == 0 ? i : std::min(split, end - 1));
    }
    const RoadPose last = SegmentPointAt(best.back(), best.back().length_m);
    start = last.position;
    heading = {std::cos(last.heading_rad), std::sin(last.heading_rad)};
    i = end;
  }
  first_sample->push_back(n - 1);
  return segments;
}

// Directions of the lead roads: the track's own over its first and last 5 m where it moves, else
// the car's forward axis.
std::pair<Eigen::Vector2d, Eigen::Vector2d> LeadDirections(const std::vector<Eigen::Isometry3d>& T_world_velo,
                                                           const std::vector<Eigen::Vector3d>& ground,
                                                           const std::vector<double>& track_s) {
  auto forward = [&](size_t a, size_t b, const Eigen::Isometry3d& T) -> Eigen::Vector2d {
    const Eigen::Vector2d d = (ground[b] - ground[a]).head<2>();
    return d.norm() > 0.5 ? Eigen::Vector2d(d.normalized()) : Eigen::Vector2d(T.linear().col(0).head<2>().normalized());
  };
  const size_t n = ground.size();
  const size_t near0 = std::upper_bound(track_s.begin(), track_s.end(), 5.0) - track_s.begin();
  const size_t near1 = std::lower_bound(track_s.begin(), track_s.end(), track_s.back() - 5.0) - track_s.begin();
  return {forward(0, std::min(near0, n - 1), T_world_velo.front()),
          forward(std::min(near1, n - 2), n - 1, T_world_velo.back())};
}

// Each segment's kind and revisit flag; each sample's segment and route arc length, then each
// frame's by its track position.
void MapFrames(const Centreline& c, const std::vector<int>& first_sample, const std::vector<double>& track_s,
               double step_m, RouteLayout* out) {
  std::vector<int> sample_segment(c.centre.size());
  std::vector<double> sample_s(c.centre.size());
  for (size_t m = 0; m < out->segments.size(); ++m) {
    const size_t inside = std::min<size_t>(first_sample[m] + 1, c.centre.size() - 1);
    out->kind.push_back(c.kind[inside]);
    out->revisit.push_back(c.revisit[inside]);
    for (int k = first_sample[m]; k <= first_sample[m + 1]; ++k) {
      sample_segment[k] = static_cast<int>(m);
      sample_s[k] = ProjectOntoSegment(out->segments[m], c.centre[k]).s_m;
    }
  }
  for (size_t i = 0; i < track_s.size(); ++i) {
    const double u = c.first_frame_sample + track_s[i] / step_m;
    const size_t a = std::min(static_cast<size_t>(u), c.centre.size() - 2);
    const double f = u - static_cast<double>(a);
    out->frame_s_m.push_back(sample_s[a] + f * (sample_s[a + 1] - sample_s[a]));
    out->frame_lane_m.push_back(c.lane_m[a] + f * (c.lane_m[a + 1] - c.lane_m[a]));
    out->frame_segment.push_back(sample_segment[f < 0.5 ? a : a + 1]);
  }
}

// The ground: the track's heights but on revisits and the lead roads (whose heights are those of
// the nearest track), held across the road (the centre gets the ego's height).
HeightField GroundOf(const Centreline& c, const RouteLayoutOptions& o) {
  std::vector<Eigen::Vector3d> heights;
  const size_t last_frame_sample = c.centre.size() - 1 - static_cast<size_t>(std::lround(o.lead_out_m / o.step_m));
  for (size_t k = c.first_frame_sample; k <= last_frame_sample; ++k) {
    if (c.revisit[k]) continue;
    heights.emplace_back(c.ego[k].x(), c.ego[k].y(), c.z[k]);
    heights.emplace_back(c.centre[k].x(), c.centre[k].y(), c.z[k]);
  }
  return HeightField(heights, o.ground);
}

}  // namespace

RouteLayout LayOutRoute(const std::vector<Eigen::Isometry3d>& T_world_velo,
                        const std::vector<double>& times_s, const RouteLayoutOptions& o) {
  RouteLayout out;
  for (const Eigen::Isometry3d& T : T_world_velo) {
    out.frame_ground.push_back(T * Eigen::Vector3d(0.0, 0.0, -o.velo_height_m));
  }
  const std::vector<double> track_s = TrackLengths(out.frame_ground);
  const auto [forward0, forward1] = LeadDirections(T_world_velo, out.frame_ground, track_s);
  Centreline c = Resample(out.frame_ground, track_s, FrameKinds(T_world_velo, times_s, track_s, o),
                          forward0, forward1, o);
  PlaceCentre(&c, o);
  std::vector<int> first_sample;
  out.segments = FitChain(c, o, &first_sample);
  MapFrames(c, first_sample, track_s, o.step_m, &out);
  out.ground = GroundOf(c, o);
  for (const Eigen::Vector3d& p : out.frame_ground) out.frame_lift_m.push_back(p.z() - out.ground.Height(p.head<2>()));
  return out;
}

}  // namespace galimo::synth
