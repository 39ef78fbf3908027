#include "sim/renderer.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numbers>
#include <stdexcept>
#include <string>

namespace sb::sim {

namespace {

// Every GL entry point is fetched through OSMesaGetProcAddress: LibTorch drags in glvnd's
// libGL, which exports the same symbols, so plain linking would depend on load order (deps.md P3).
#define SB_GL_FUNCTIONS(X)                                                                                       \
  X(glViewport) X(glPixelStorei) X(glClearColor) X(glClearStencil) X(glClear) X(glEnable) X(glDisable) X(glMatrixMode)              \
  X(glLoadIdentity) X(glLoadMatrixd) X(glMultMatrixd) X(glPushMatrix) X(glPopMatrix) X(glTranslated) X(glScaled)   \
  X(glLightfv) X(glLightf) X(glLightModelfv) X(glLightModeli) X(glMaterialfv) X(glMaterialf) X(glShadeModel)       \
  X(glGenLists) X(glNewList) X(glEndList) X(glCallList) X(glDeleteLists) X(glBegin) X(glEnd) X(glVertex3d)         \
  X(glNormal3d) X(glColor4f) X(glTexCoord2d) X(glGenTextures) X(glBindTexture) X(glTexImage2D) X(glTexParameteri)  \
  X(glTexEnvi) X(glDeleteTextures) X(glBlendFunc) X(glDepthMask) X(glStencilFunc) X(glStencilOp) X(glFrontFace)    \
  X(glCullFace) X(glFinish) X(glHint) X(glGetString)

struct Gl {
#define SB_GL_MEMBER(name) decltype(&::name) name = nullptr;
  SB_GL_FUNCTIONS(SB_GL_MEMBER)
#undef SB_GL_MEMBER
  void load() {
#define SB_GL_LOAD(fn)                                                              \
  fn = reinterpret_cast<decltype(fn)>(OSMesaGetProcAddress(#fn));                   \
  if (!fn) throw std::runtime_error("OSMesa does not provide " #fn);
    SB_GL_FUNCTIONS(SB_GL_LOAD)
#undef SB_GL_LOAD
  }
};

constexpr float kRobotRgb[3] = {0.7f, 0.5f, 0.3f};
constexpr float kCheckA[3] = {0.1f, 0.2f, 0.3f};
constexpr float kCheckB[3] = {0.2f, 0.3f, 0.4f};
constexpr float kSkyTop[3] = {0.4f, 0.6f, 0.8f};
constexpr double kNear = 0.02, kFar = 100.0;  // znear, zfar times the models' extent 2

// MuJoCo's gradient skybox colour for a view direction with elevation `el` (radians).
void sky_colour(double el, float out[3]) {
  const double e = el / (std::numbers::pi / 2);
  const double alpha = std::clamp(0.5 * (1.0 + std::sqrt(2.0) * e / std::sqrt(1.0 + e * e)), 0.0, 1.0);
  for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(alpha * kSkyTop[c]);
}

Eigen::Matrix4d perspective(double fovy_deg, double aspect) {
  const double f = 1.0 / std::tan(fovy_deg * std::numbers::pi / 360.0);
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = f / aspect;
  m(1, 1) = f;
  m(2, 2) = (kFar + kNear) / (kNear - kFar);
  m(2, 3) = 2.0 * kFar * kNear / (kNear - kFar);
  m(3, 2) = -1.0;
  return m;
}

Eigen::Matrix4d view_matrix(const CameraFrame& cam) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d& f = cam.forward;
  const Eigen::Vector3d s = f.cross(cam.up).normalized();
  const Eigen::Vector3d u = s.cross(f);
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(cam.eye);
  m(1, 3) = -u.dot(cam.eye);
  m(2, 3) = f.dot(cam.eye);
  return m;
}

// Model matrix that maps the unit capsule frame (axis +z, centred) onto a world segment.
Eigen::Matrix4d capsule_model(const CapsuleGeom& g) {
  const Eigen::Vector3d axis = g.to - g.from;
  const double len = axis.norm();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (len > 1e-12) m.block<3, 3>(0, 0) = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / len).toRotationMatrix();
  m.block<3, 1>(0, 3) = 0.5 * (g.from + g.to);
  return m;
}

}  // namespace

struct Renderer::Impl {
  Gl gl;
  OSMesaContext ctx = nullptr;
  std::vector<std::uint8_t> framebuffer;  // RGBA, supersampled
  int fb_width = 0, fb_height = 0;
  GLuint sky_list = 0, floor_texture = 0;
  std::map<std::pair<long, long>, GLuint> capsule_lists;  // keyed by (radius, length) in micrometres

  ~Impl() {
    if (!ctx) return;
    make_current();
    for (auto& [key, list] : capsule_lists) gl.glDeleteLists(list, 1);
    if (sky_list) gl.glDeleteLists(sky_list, 1);
    if (floor_texture) gl.glDeleteTextures(1, &floor_texture);
    OSMesaDestroyContext(ctx);
  }

  void make_current() {
    if (OSMesaGetCurrentContext() == ctx) return;
    if (!OSMesaMakeCurrent(ctx, framebuffer.data(), GL_UNSIGNED_BYTE, fb_width, fb_height))
      throw std::runtime_error("OSMesaMakeCurrent failed");
    OSMesaPixelStore(OSMESA_Y_UP, 0);  // row 0 at the top, as dm_control returns images
  }

  GLuint capsule_list(double radius, double length) {
    const std::pair<long, long> key{std::lround(radius * 1e6), std::lround(length * 1e6)};
    if (auto it = capsule_lists.find(key); it != capsule_lists.end()) return it->second;
    constexpr int kSlices = 8, kRings = 2;  // per hemisphere; a capsule spans a few pixels at 64x64
    const double hl = length / 2;
    // Profile from the bottom pole to the top pole; the equator appears twice (cylinder).
    std::vector<std::pair<double, double>> profile;  // (latitude, z offset)
    for (int r = 0; r <= kRings; ++r) profile.emplace_back(-std::numbers::pi / 2 + std::numbers::pi / 2 * r / kRings, -hl);
    for (int r = 0; r <= kRings; ++r) profile.emplace_back(std::numbers::pi / 2 * r / kRings, hl);
    const GLuint list = gl.glGenLists(1);
    gl.glNewList(list, GL_COMPILE);
    for (std::size_t r = 0; r + 1 < profile.size(); ++r) {
      gl.glBegin(GL_TRIANGLE_STRIP);
      for (int s = 0; s <= kSlices; ++s) {
        const double phi = 2 * std::numbers::pi * s / kSlices;
        for (std::size_t k : {r + 1, r}) {
          const auto [lat, zo] = profile[k];
          const double nx = std::cos(lat) * std::cos(phi), ny = std::cos(lat) * std::sin(phi), nz = std::sin(lat);
          gl.glNormal3d(nx, ny, nz);
          gl.glVertex3d(radius * nx, radius * ny, radius * nz + zo);
        }
      }
      gl.glEnd();
    }
    gl.glEndList();
    capsule_lists[key] = list;
    return list;
  }

  void build_static_resources() {
    // Sky: a sphere around the eye with per-vertex gradient colours; it moves with the eye,
    // so its colour depends only on the view direction, like MuJoCo's skybox.
    constexpr int kStacks = 12, kSlices = 12;
    sky_list = gl.glGenLists(1);
    gl.glNewList(sky_list, GL_COMPILE);
    for (int i = 0; i < kStacks; ++i) {
      gl.glBegin(GL_TRIANGLE_STRIP);
      for (int j = 0; j <= kSlices; ++j) {
        const double phi = 2 * std::numbers::pi * j / kSlices;
        for (int k : {i + 1, i}) {
          const double lat = -std::numbers::pi / 2 + std::numbers::pi * k / kStacks;
          float c[3];
          sky_colour(lat, c);
          gl.glColor4f(c[0], c[1], c[2], 1.0f);
          gl.glVertex3d(std::cos(lat) * std::cos(phi), std::cos(lat) * std::sin(phi), std::sin(lat));
        }
      }
      gl.glEnd();
    }
    gl.glEndList();

    // Floor checker: one texture tile = 2 m x 2 m with four 1 m squares (sim.md 4.4), with
    // mip levels averaged by hand so distant squares blend instead of aliasing.
    gl.glGenTextures(1, &floor_texture);
    gl.glBindTexture(GL_TEXTURE_2D, floor_texture);
    int size = 256;
    std::vector<std::uint8_t> level(static_cast<std::size_t>(size) * size * 3);
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const float* c = ((x < size / 2) != (y < size / 2)) ? kCheckB : kCheckA;
        for (int ch = 0; ch < 3; ++ch) level[(static_cast<std::size_t>(y) * size + x) * 3 + ch] = static_cast<std::uint8_t>(std::lround(c[ch] * 255));
      }
    // Tightly packed RGB rows: with GL's default 4-byte row alignment the 2x2 and 1x1 mip levels
    // (6- and 3-byte rows) would be read past the buffer's end, so far-away floor pixels would
    // depend on heap garbage and differ from process to process.
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    for (int lod = 0;; ++lod) {
      gl.glTexImage2D(GL_TEXTURE_2D, lod, GL_RGB, size, size, 0, GL_RGB, GL_UNSIGNED_BYTE, level.data());
      if (size == 1) break;
      const int half = size / 2;
      std::vector<std::uint8_t> next(static_cast<std::size_t>(half) * half * 3);
      for (int y = 0; y < half; ++y)
        for (int x = 0; x < half; ++x)
          for (int ch = 0; ch < 3; ++ch) {
            int sum = 0;
            for (int dy = 0; dy < 2; ++dy)
              for (int dx = 0; dx < 2; ++dx) sum += level[(static_cast<std::size_t>(2 * y + dy) * size + 2 * x + dx) * 3 + ch];
            next[(static_cast<std::size_t>(y) * half + x) * 3 + ch] = static_cast<std::uint8_t>((sum + 2) / 4);
          }
      level.swap(next);
      size = half;
    }
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    gl.glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
  }

  void setup_fixed_state() {
    gl.glEnable(GL_DEPTH_TEST);
    gl.glEnable(GL_CULL_FACE);
    gl.glCullFace(GL_BACK);
    gl.glShadeModel(GL_SMOOTH);
    gl.glEnable(GL_NORMALIZE);
    const float zero[4] = {0, 0, 0, 1};
    gl.glLightModelfv(GL_LIGHT_MODEL_AMBIENT, zero);
    gl.glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, GL_TRUE);
    // Headlight (common/visual.xml): directional along the view axis.
    const float head_ambient[4] = {0.4f, 0.4f, 0.4f, 1}, head_diffuse[4] = {0.8f, 0.8f, 0.8f, 1}, head_specular[4] = {0.1f, 0.1f, 0.1f, 1};
    gl.glLightfv(GL_LIGHT0, GL_AMBIENT, head_ambient);
    gl.glLightfv(GL_LIGHT0, GL_DIFFUSE, head_diffuse);
    gl.glLightfv(GL_LIGHT0, GL_SPECULAR, head_specular);
    // Model light: a spotlight 2 m above the robot, pointing down, cutoff 45 deg, exponent 10.
    const float spot_diffuse[4] = {0.7f, 0.7f, 0.7f, 1}, spot_specular[4] = {0.3f, 0.3f, 0.3f, 1};
    gl.glLightfv(GL_LIGHT1, GL_AMBIENT, zero);
    gl.glLightfv(GL_LIGHT1, GL_DIFFUSE, spot_diffuse);
    gl.glLightfv(GL_LIGHT1, GL_SPECULAR, spot_specular);
    gl.glLightf(GL_LIGHT1, GL_SPOT_CUTOFF, 45.0f);
    gl.glLightf(GL_LIGHT1, GL_SPOT_EXPONENT, 10.0f);
    gl.glEnable(GL_LIGHT0);
    gl.glEnable(GL_LIGHT1);
    gl.glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    gl.glHint(GL_PERSPECTIVE_CORRECTION_HINT, GL_NICEST);
  }

  void set_material(const float rgb[3], float alpha, float specular, float shininess) {
    const float colour[4] = {rgb[0], rgb[1], rgb[2], alpha};
    const float spec[4] = {specular, specular, specular, alpha};
    gl.glMaterialfv(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE, colour);
    gl.glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, spec);
    gl.glMaterialf(GL_FRONT_AND_BACK, GL_SHININESS, shininess);
  }

  void draw_robot(const Scene& scene) {
    for (const CapsuleGeom& g : scene.capsules) {
      const GLuint list = capsule_list(g.radius, (g.to - g.from).norm());
      gl.glPushMatrix();
      const Eigen::Matrix4d model = capsule_model(g);
      gl.glMultMatrixd(model.data());
      gl.glCallList(list);
      gl.glPopMatrix();
    }
  }
};

Renderer::Renderer(const RenderOptions& options) : options_(options), impl_(std::make_unique<Impl>()) {
  if (options_.width <= 0 || options_.height <= 0 || options_.supersample < 1)
    throw std::invalid_argument("renderer: image size and supersample factor must be positive");
  // llvmpipe's rasteriser threads cost more than they give at 64x64 (deps.md P12); the
  // user's own setting wins. Mesa reads it when the first context is created.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  Impl& im = *impl_;
  im.fb_width = options_.width * options_.supersample;
  im.fb_height = options_.height * options_.supersample;
  im.framebuffer.assign(static_cast<std::size_t>(im.fb_width) * im.fb_height * 4, 0);
  im.ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!im.ctx) throw std::runtime_error("OSMesaCreateContextExt failed (is libosmesa6 installed?)");
  im.make_current();
  im.gl.load();
  im.setup_fixed_state();
  im.build_static_resources();
}

Renderer::~Renderer() = default;

void Renderer::render(const Scene& scene, const CameraFrame& camera, Image& out) {
  Impl& im = *impl_;
  Gl& gl = im.gl;
  im.make_current();
  gl.glViewport(0, 0, im.fb_width, im.fb_height);
  gl.glClearColor(0, 0, 0, 1);
  gl.glClearStencil(0);
  gl.glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);

  gl.glMatrixMode(GL_PROJECTION);
  const Eigen::Matrix4d proj = perspective(options_.fovy_deg, static_cast<double>(options_.width) / options_.height);
  gl.glLoadMatrixd(proj.data());
  gl.glMatrixMode(GL_MODELVIEW);
  gl.glLoadIdentity();
  const float head_dir[4] = {0, 0, 1, 0};  // eye space: light travels along the view axis
  gl.glLightfv(GL_LIGHT0, GL_POSITION, head_dir);
  const Eigen::Matrix4d view = view_matrix(camera);
  gl.glLoadMatrixd(view.data());
  const float spot_pos[4] = {static_cast<float>(scene.spotlight.x()), static_cast<float>(scene.spotlight.y()),
                             static_cast<float>(scene.spotlight.z()), 1};
  const float spot_dir[3] = {0, 0, -1};
  gl.glLightfv(GL_LIGHT1, GL_POSITION, spot_pos);
  gl.glLightfv(GL_LIGHT1, GL_SPOT_DIRECTION, spot_dir);

  // Sky.
  gl.glDisable(GL_DEPTH_TEST);
  gl.glDisable(GL_LIGHTING);
  gl.glDisable(GL_CULL_FACE);
  gl.glPushMatrix();
  gl.glTranslated(camera.eye.x(), camera.eye.y(), camera.eye.z());
  gl.glScaled(10, 10, 10);
  gl.glCallList(im.sky_list);
  gl.glPopMatrix();
  gl.glEnable(GL_CULL_FACE);
  gl.glEnable(GL_LIGHTING);

  // Floor strip, marking its pixels in the stencil so that the reflection stays inside it.
  gl.glEnable(GL_STENCIL_TEST);
  gl.glStencilFunc(GL_ALWAYS, 1, 0xff);
  gl.glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
  gl.glEnable(GL_TEXTURE_2D);
  const float white[3] = {1, 1, 1};
  im.set_material(white, 1.0f, 0.0f, 0.0f);
  gl.glBindTexture(GL_TEXTURE_2D, im.floor_texture);
  gl.glBegin(GL_TRIANGLE_STRIP);
  gl.glNormal3d(0, 0, 1);
  const double x0 = scene.floor_x_min, x1 = scene.floor_x_max, w = scene.floor_half_width;
  gl.glTexCoord2d(x0 / 2, -w / 2), gl.glVertex3d(x0, -w, 0);
  gl.glTexCoord2d(x1 / 2, -w / 2), gl.glVertex3d(x1, -w, 0);
  gl.glTexCoord2d(x0 / 2, w / 2), gl.glVertex3d(x0, w, 0);
  gl.glTexCoord2d(x1 / 2, w / 2), gl.glVertex3d(x1, w, 0);
  gl.glEnd();
  gl.glDisable(GL_TEXTURE_2D);
  gl.glEnable(GL_DEPTH_TEST);

  if (options_.reflection) {
    gl.glStencilFunc(GL_EQUAL, 1, 0xff);
    gl.glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    gl.glEnable(GL_BLEND);
    im.set_material(kRobotRgb, 0.2f, 0.5f, 64.0f);
    gl.glPushMatrix();
    gl.glScaled(1, 1, -1);
    gl.glFrontFace(GL_CW);  // the mirror flips the winding
    im.draw_robot(scene);
    gl.glFrontFace(GL_CCW);
    gl.glPopMatrix();
    gl.glDisable(GL_BLEND);
    gl.glClear(GL_DEPTH_BUFFER_BIT);
  }
  gl.glDisable(GL_STENCIL_TEST);

  im.set_material(kRobotRgb, 1.0f, 0.5f, 64.0f);
  im.draw_robot(scene);
  gl.glFinish();

  // Average s x s blocks into the RGB output (a plain RGBA -> RGB copy when s = 1).
  const int s = options_.supersample;
  out.width = options_.width;
  out.height = options_.height;
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  const std::uint8_t* src = im.framebuffer.data();
  std::uint8_t* dst = out.rgb.data();
  if (s == 1) {
    const std::size_t n = static_cast<std::size_t>(out.width) * out.height;
    for (std::size_t i = 0; i < n; ++i) {
      dst[3 * i] = src[4 * i];
      dst[3 * i + 1] = src[4 * i + 1];
      dst[3 * i + 2] = src[4 * i + 2];
    }
    return;
  }
  const int n = s * s;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int dy = 0; dy < s; ++dy) {
          const std::uint8_t* row = src + (static_cast<std::size_t>(y * s + dy) * im.fb_width + x * s) * 4 + c;
          for (int dx = 0; dx < s; ++dx) sum += row[dx * 4];
        }
        dst[(static_cast<std::size_t>(y) * out.width + x) * 3 + c] = static_cast<std::uint8_t>((sum + n / 2) / n);
      }
}

}  // namespace sb::sim
