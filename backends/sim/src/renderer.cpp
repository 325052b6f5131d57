#include "spacemind/sim/renderer.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

namespace sm::sim {

double CameraModel::focal_px() const { return (width / 2.0) / std::tan(rad(hfov_deg) / 2.0); }

struct Renderer::Embree {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Embree() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

Renderer::Renderer(const SatelliteModel& model, CameraModel camera, LidarModel lidar, Lighting light)
    : model_(model), camera_(camera), lidar_(lidar), light_(light), rt_(std::make_unique<Embree>()) {
  rt_->device = rtcNewDevice("threads=1");
  if (!rt_->device) throw std::runtime_error("Embree device creation failed");
  rt_->scene = rtcNewScene(rt_->device);
  rtcSetSceneFlags(rt_->scene, RTC_SCENE_FLAG_ROBUST);
  for (std::size_t i = 0; i < model_.parts.size(); ++i) {
    const Mesh& m = model_.parts[i].mesh;
    RTCGeometry g = rtcNewGeometry(rt_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v =
        static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), m.vertices.size()));
    for (std::size_t k = 0; k < m.vertices.size(); ++k)
      for (int c = 0; c < 3; ++c) v[3 * k + c] = m.vertices[k][c];
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), m.triangles.size()));
    for (std::size_t k = 0; k < m.triangles.size(); ++k)
      for (int c = 0; c < 3; ++c) idx[3 * k + c] = m.triangles[k][c];
    rtcCommitGeometry(g);
    unsigned id = rtcAttachGeometry(rt_->scene, g);
    if (id != i) throw std::logic_error("Embree geometry ids out of order");
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(rt_->scene);
}

Renderer::~Renderer() = default;

Renderer::Hit Renderer::cast(const Vec3& o, const Vec3& d, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = tnear;
  rh.ray.tfar = tfar;
  rh.ray.mask = 0xffffffffu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rt_->scene, &ctx, &rh);
  Hit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.hit = true;
  h.t = rh.ray.tfar;
  h.part = static_cast<int>(rh.hit.geomID);
  Vec3 n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  n.normalize();
  if (n.dot(d) > 0) n = -n;  // two-sided
  h.normal_target = n;
  return h;
}

bool Renderer::occluded(const Vec3& o, const Vec3& d, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r{};
  r.org_x = static_cast<float>(o.x());
  r.org_y = static_cast<float>(o.y());
  r.org_z = static_cast<float>(o.z());
  r.dir_x = static_cast<float>(d.x());
  r.dir_y = static_cast<float>(d.y());
  r.dir_z = static_cast<float>(d.z());
  r.tnear = 0.0f;
  r.tfar = tfar;
  r.mask = 0xffffffffu;
  rtcOccluded1(rt_->scene, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar = -inf on occlusion
}

namespace {

// Display gamma through a table: linear sensor value in [0, 1] (clipped like a sensor) -> 8 bit.
const std::vector<std::uint8_t>& gamma_table() {
  static const std::vector<std::uint8_t> t = [] {
    std::vector<std::uint8_t> g(4097);
    for (int i = 0; i <= 4096; ++i) g[i] = static_cast<std::uint8_t>(std::lround(std::pow(i / 4096.0, 1.0 / 2.2) * 255.0));
    return g;
  }();
  return t;
}

// What every tile of one frame needs: the camera in the target frame, the sun, the gain, the
// pixel window that can see the target, and the images written.
struct Frame {
  int W = 0, H = 0;
  int u0 = 0, u1 = 0, v0 = 0, v1 = 0;  // pixels inside the projection of the target's bounding sphere
  Eigen::Matrix3f R;                   // camera axes in the target frame
  Eigen::Vector3f cam, sun;            // camera position and direction to the sun, target frame
  float cx = 0, cy = 0, inv_f = 0;
  double gain = 1;
  Image8* rgb = nullptr;
  Image8* seg = nullptr;
};

// Only pixels inside the projection of the target's bounding sphere can see it.
void visible_window(const Vec3& c_cam, double R, double f, Frame& fr) {
  fr.u0 = 0, fr.u1 = fr.W, fr.v0 = 0, fr.v1 = fr.H;
  if (c_cam.x() - R > 0.05) {
    double umin = 1e18, umax = -1e18, vmin = 1e18, vmax = -1e18;
    for (int k = 0; k < 8; ++k) {
      Vec3 p = c_cam + Vec3((k & 1) ? R : -R, (k & 2) ? R : -R, (k & 4) ? R : -R);
      double u = fr.cx + f * p.y() / p.x(), v = fr.cy + f * p.z() / p.x();
      umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, v), vmax = std::max(vmax, v);
    }
    fr.u0 = std::clamp(static_cast<int>(std::floor(umin)), 0, fr.W);
    fr.u1 = std::clamp(static_cast<int>(std::ceil(umax)) + 1, 0, fr.W);
    fr.v0 = std::clamp(static_cast<int>(std::floor(vmin)), 0, fr.H);
    fr.v1 = std::clamp(static_cast<int>(std::ceil(vmax)) + 1, 0, fr.H);
  } else if (c_cam.x() + R < 0) {
    fr.u1 = fr.u0, fr.v1 = fr.v0;  // target entirely behind the camera
  }
}

// One 4x4 tile at (tu, tv): a 16-ray packet of primary rays (coherent), one shadow packet for the
// lit hits, then the pixels.
void trace_tile(RTCScene scene, RTCIntersectContext& ctx, const SatelliteModel& model, const Lighting& light, const Frame& fr, int tu,
                int tv) {
  const float inf = std::numeric_limits<float>::infinity();
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  Eigen::Vector3f dirs[16];
  for (int k = 0; k < 16; ++k) {
    const int u = tu + (k & 3), v = tv + (k >> 2);
    valid[k] = (u < fr.u1 && v < fr.v1) ? -1 : 0;
    dirs[k] = (fr.R * Eigen::Vector3f(1.0f, (u + 0.5f - fr.cx) * fr.inv_f, (v + 0.5f - fr.cy) * fr.inv_f)).normalized();
    rh.ray.org_x[k] = fr.cam.x();
    rh.ray.org_y[k] = fr.cam.y();
    rh.ray.org_z[k] = fr.cam.z();
    rh.ray.dir_x[k] = dirs[k].x();
    rh.ray.dir_y[k] = dirs[k].y();
    rh.ray.dir_z[k] = dirs[k].z();
    rh.ray.tnear[k] = 0.0f;
    rh.ray.tfar[k] = inf;
    rh.ray.mask[k] = 0xffffffffu;
    rh.ray.flags[k] = 0;
    rh.ray.time[k] = 0.0f;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
  }
  rtcIntersect16(valid, scene, &ctx, &rh);
  alignas(64) RTCRay16 sh;
  alignas(64) int shadow_valid[16];
  float ndl[16];
  for (int k = 0; k < 16; ++k) {
    shadow_valid[k] = 0;
    ndl[k] = 0;
    if (!valid[k] || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
    Eigen::Vector3f n(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]);
    n.normalize();
    if (n.dot(dirs[k]) > 0) n = -n;  // two-sided
    ndl[k] = n.dot(fr.sun);
    if (!fr.rgb || ndl[k] <= 0) continue;
    const Eigen::Vector3f p = fr.cam + dirs[k] * rh.ray.tfar[k] + n * 1e-4f;
    shadow_valid[k] = -1;
    sh.org_x[k] = p.x();
    sh.org_y[k] = p.y();
    sh.org_z[k] = p.z();
    sh.dir_x[k] = fr.sun.x();
    sh.dir_y[k] = fr.sun.y();
    sh.dir_z[k] = fr.sun.z();
    sh.tnear[k] = 0.0f;
    sh.tfar[k] = 1e3f;
    sh.mask[k] = 0xffffffffu;
    sh.flags[k] = 0;
    sh.time[k] = 0.0f;
  }
  if (fr.rgb) {
    RTCIntersectContext sctx;
    rtcInitIntersectContext(&sctx);
    rtcOccluded16(shadow_valid, scene, &sctx, &sh);
  }
  const auto& gamma = gamma_table();
  for (int k = 0; k < 16; ++k) {
    if (!valid[k] || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
    const int u = tu + (k & 3), v = tv + (k >> 2);
    const std::size_t px = (static_cast<std::size_t>(v) * fr.W + u) * 3;
    const Part& part = model.parts[rh.hit.geomID[k]];
    if (fr.seg) {
      const auto& c = model.classes[part.part_class].seg;
      fr.seg->pixels[px] = c[0], fr.seg->pixels[px + 1] = c[1], fr.seg->pixels[px + 2] = c[2];
    }
    if (!fr.rgb) continue;
    double lit = light.ambient;
    if (shadow_valid[k] && sh.tfar[k] >= 0) lit += light.sun * ndl[k];  // tfar = -inf when occluded
    for (int c = 0; c < 3; ++c) {
      const double linear = std::clamp(fr.gain * part.albedo[c] * lit, 0.0, 1.0);
      fr.rgb->pixels[px + c] = gamma[static_cast<std::size_t>(linear * 4096.0 + 0.5)];
    }
  }
}

}  // namespace

void Renderer::render(const Pose& servicer, double exposure_ev, Image8* rgb, Image8* seg) const {
  Frame fr;
  fr.W = camera_.width, fr.H = camera_.height;
  for (Image8* img : {rgb, seg}) {
    if (!img) continue;
    img->width = fr.W;
    img->height = fr.H;
    img->channels = 3;
    img->pixels.assign(static_cast<std::size_t>(fr.W) * fr.H * 3, 0);
  }
  fr.rgb = rgb, fr.seg = seg;
  const Quat to_target = target_q_.conjugate();
  const Vec3 cam_w = camera_position(servicer);
  fr.R = (to_target * servicer.orientation).toRotationMatrix().cast<float>();
  fr.cam = (to_target * cam_w).cast<float>();
  fr.sun = (to_target * light_.to_sun).cast<float>();
  const double f = camera_.focal_px();
  fr.cx = static_cast<float>(fr.W / 2.0), fr.cy = static_cast<float>(fr.H / 2.0), fr.inv_f = static_cast<float>(1.0 / f);
  fr.gain = light_.exposure_gain * std::pow(2.0, exposure_ev);
  const Vec3 c_cam = servicer.orientation.conjugate() * (Vec3::Zero() - cam_w);  // target centre, camera frame
  visible_window(c_cam, model_.bounding_radius() * 1.01 + 1e-3, f, fr);
  // One band: every `stride`-th row of 4x4 tiles from `first`. Bands write disjoint rows; Embree
  // queries on a committed scene are thread-safe.
  auto band = [&](int first, int stride) {
    RTCIntersectContext ctx;  // per thread: Embree may write to it during traversal
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (int tv = fr.v0 + 4 * first; tv < fr.v1; tv += 4 * stride)
      for (int tu = fr.u0; tu < fr.u1; tu += 4) trace_tile(rt_->scene, ctx, model_, light_, fr, tu, tv);
  };
  const int tile_rows = (fr.v1 - fr.v0 + 3) / 4, n = std::min(threads_, std::max(1, tile_rows / 8));
  std::vector<std::thread> helpers;
  for (int t = 1; t < n; ++t) helpers.emplace_back(band, t, n);
  band(0, n);
  for (auto& h : helpers) h.join();
}

LidarScan Renderer::lidar(const Pose& servicer, std::mt19937_64& noise, std::uint64_t sample_seed) const {
  LidarScan scan;
  const Quat to_target = target_q_.conjugate();
  const Vec3 cam_t = to_target * camera_position(servicer);
  const Mat3 cam_R = (to_target * servicer.orientation).toRotationMatrix();
  std::normal_distribution<double> gauss(0.0, lidar_.noise_sigma_m > 0 ? lidar_.noise_sigma_m : 1.0);
  std::vector<float> all;
  for (int r = 0; r < lidar_.rows; ++r) {
    double el = rad(lidar_.vfov_deg) * ((r + 0.5) / lidar_.rows - 0.5);
    for (int c = 0; c < lidar_.columns; ++c) {
      double az = rad(lidar_.hfov_deg) * ((c + 0.5) / lidar_.columns - 0.5);
      Vec3 d_cam(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), -std::sin(el));
      Hit h = cast(cam_t, cam_R * d_cam, static_cast<float>(lidar_.range_min_m), static_cast<float>(lidar_.range_max_m));
      if (!h.hit) continue;
      double range = h.t + (lidar_.noise_sigma_m > 0 ? gauss(noise) : 0.0);
      if (range < lidar_.range_min_m || range > lidar_.range_max_m) continue;
      Vec3 p = d_cam * range;
      all.insert(all.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
    }
  }
  scan.total_points = all.size() / 3;
  if (scan.total_points <= static_cast<std::size_t>(lidar_.max_points)) {
    scan.xyz = std::move(all);
    return scan;
  }
  // Same count -> same indices (the reference samples with a fixed seed), kept in scan order.
  std::vector<std::size_t> idx(scan.total_points);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 pick(sample_seed ^ scan.total_points);
  std::shuffle(idx.begin(), idx.end(), pick);
  idx.resize(lidar_.max_points);
  std::sort(idx.begin(), idx.end());
  scan.xyz.reserve(idx.size() * 3);
  for (auto i : idx) scan.xyz.insert(scan.xyz.end(), {all[3 * i], all[3 * i + 1], all[3 * i + 2]});
  return scan;
}

LidarScan Renderer::scan2d(const Pose& servicer, int beams, std::mt19937_64& noise) const {
  LidarScan scan;
  const Quat to_target = target_q_.conjugate();
  const Vec3 o = to_target * camera_position(servicer);
  const Mat3 R = (to_target * servicer.orientation).toRotationMatrix();
  std::normal_distribution<double> gauss(0.0, lidar_.noise_sigma_m > 0 ? lidar_.noise_sigma_m : 1.0);
  scan.angle_min = -M_PI;
  scan.angle_increment = 2 * M_PI / beams;
  scan.angle_max = M_PI - scan.angle_increment;
  scan.range_min = lidar_.range_min_m;
  scan.range_max = lidar_.range_max_m;
  for (int i = 0; i < beams; ++i) {
    const double a = scan.angle_min + i * scan.angle_increment;
    const Vec3 d(std::cos(a), std::sin(a), 0.0);
    Hit h = cast(o, R * d, static_cast<float>(lidar_.range_min_m), static_cast<float>(lidar_.range_max_m));
    if (!h.hit) continue;
    const double r = h.t + (lidar_.noise_sigma_m > 0 ? gauss(noise) : 0.0);
    if (r < lidar_.range_min_m || r > lidar_.range_max_m) continue;
    scan.xyz.insert(scan.xyz.end(), {static_cast<float>(r * d.x()), static_cast<float>(r * d.y()), 0.0f});
  }
  scan.total_points = scan.xyz.size() / 3;
  return scan;
}

bool Renderer::inside(const Vec3& p) const {
  // Parity of crossings along three skewed directions; inside only when all three agree. One
  // direction alone is fooled by open surfaces (a heat-shield cone, a dish): a point in front of
  // them crosses them once along one ray and not at all along the others.
  const Vec3 dirs[3] = {Vec3(1.0, 0.0137, 0.0071).normalized(), Vec3(-0.0113, 1.0, 0.0191).normalized(),
                        Vec3(0.0173, -0.0089, 1.0).normalized()};
  for (const Vec3& d : dirs) {
    int crossings = 0;
    float t = 0.0f;
    for (int i = 0; i < 64; ++i) {
      Hit h = cast(p, d, t, std::numeric_limits<float>::infinity());
      if (!h.hit) break;
      ++crossings;
      t = h.t + 1e-4f;
    }
    if (crossings % 2 == 0) return false;
  }
  return true;
}

bool Renderer::collides(const Pose& from, const Pose& to, const Vec3& half) const {
  const Quat to_target = target_q_.conjugate();
  // Samples on a 3x3x3 grid over the body box: swept from the start pose to the end pose.
  std::vector<Vec3> samples;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      for (int k = -1; k <= 1; ++k) samples.emplace_back(i * half.x(), j * half.y(), k * half.z());
  for (const auto& s : samples) {
    Vec3 a = to_target * (from.position + from.orientation * s);
    Vec3 b = to_target * (to.position + to.orientation * s);
    double len = (b - a).norm();
    if (len > 1e-9 && cast(a, (b - a) / len, 0.0f, static_cast<float>(len)).hit) return true;
    if (inside(b)) return true;
  }
  // Edges of the box at the end pose catch thin parts (panels) passing between the samples.
  auto corner = [&](int i) { return Vec3((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(), (i & 4) ? half.z() : -half.z()); };
  for (int a = 0; a < 8; ++a)
    for (int bit = 0; bit < 3; ++bit) {
      if (a & (1 << bit)) continue;
      Vec3 wa = to_target * (to.position + to.orientation * corner(a));
      Vec3 wb = to_target * (to.position + to.orientation * corner(a | (1 << bit)));
      double len = (wb - wa).norm();
      if (cast(wa, (wb - wa) / len, 0.0f, static_cast<float>(len)).hit) return true;
    }
  return false;
}

namespace {
// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  Vec3 ab = b - a, ac = c - a, ap = p - a;
  double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  Vec3 bp = p - b;
  double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  Vec3 cp = p - c;
  double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}
}  // namespace

double Renderer::surface_distance(const Vec3& world_point) const {
  const Vec3 p = target_q_.conjugate() * world_point;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& part : model_.parts) {
    const auto& V = part.mesh.vertices;
    for (const auto& t : part.mesh.triangles) {
      Vec3 q = closest_on_triangle(p, V[t[0]].cast<double>(), V[t[1]].cast<double>(), V[t[2]].cast<double>());
      best = std::min(best, (q - p).squaredNorm());
    }
  }
  return std::sqrt(best);
}

bool Renderer::project(const Pose& servicer, const Vec3& world_point, double* u, double* v) const {
  Vec3 p = servicer.orientation.conjugate() * (world_point - camera_position(servicer));
  if (p.x() <= 1e-6) return false;
  const double f = camera_.focal_px();
  *u = camera_.width / 2.0 + f * p.y() / p.x();
  *v = camera_.height / 2.0 + f * p.z() / p.x();
  return true;
}

}  // namespace sm::sim
