#include "robdvt/sim/offscreen_renderer.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#if ROBDVT_HAVE_OSMESA
#include <GL/osmesa.h>
#include <dlfcn.h>
#endif

namespace robdvt {

void RgbImage::resize(int new_width, int new_height) {
  width = new_width;
  height = new_height;
  data.resize(static_cast<std::size_t>(3) * new_width * new_height);
}

void DepthImage::resize(int new_width, int new_height) {
  width = new_width;
  height = new_height;
  data.resize(static_cast<std::size_t>(new_width) * new_height);
}

namespace {

constexpr double kPi = 3.14159265358979323846;

void checkImageSize(const mjModel* model, int width, int height) {
  if (model == nullptr) throw std::invalid_argument("OffscreenRenderer: model is null");
  const int off_width = model->vis.global.offwidth;
  const int off_height = model->vis.global.offheight;
  if (width <= 0 || height <= 0 || width > off_width || height > off_height) {
    std::ostringstream message;
    message << "OffscreenRenderer: image size " << width << "x" << height
            << " must be positive and fit the model's offscreen buffer " << off_width << "x"
            << off_height << " (raise <visual><global offwidth=\"...\" offheight=\"...\"/> in the MJCF)";
    throw std::invalid_argument(message.str());
  }
}

// Swaps row r with row (rows − 1 − r) of a row-major buffer with `row_size` elements per row.
template <typename T>
void flipRows(T* data, int rows, std::size_t row_size) {
  for (int top = 0, bottom = rows - 1; top < bottom; ++top, --bottom) {
    std::swap_ranges(data + top * row_size, data + (top + 1) * row_size, data + bottom * row_size);
  }
}

}  // namespace

#if ROBDVT_HAVE_OSMESA

struct OffscreenRenderer::Gl {
  OSMesaContext context = nullptr;
  // OSMesa's default framebuffer. MuJoCo draws into its own offscreen FBO; this buffer only has to
  // exist for the context to be made current, and is sized like MuJoCo's offscreen buffer.
  std::vector<std::uint8_t> window_buffer;
  int window_width = 0;
  int window_height = 0;
  mjvScene scene;
  mjvOption option;
  mjvPerturb perturb;
  mjrContext render_context;
  bool scene_made = false;
  bool render_context_made = false;

  bool makeCurrent() {
    return OSMesaMakeCurrent(context, window_buffer.data(), GL_UNSIGNED_BYTE, window_width,
                             window_height) == GL_TRUE;
  }
  static void release() { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }

  // Frees everything; the context must be current (or null) on the calling thread.
  void destroy(bool context_current) {
    if (render_context_made && context_current) mjr_freeContext(&render_context);
    render_context_made = false;
    if (scene_made) mjv_freeScene(&scene);
    scene_made = false;
    if (context_current) release();
    if (context != nullptr) OSMesaDestroyContext(context);
    context = nullptr;
  }

  // Keeps the context current on this thread for one public call.
  class Current {
   public:
    explicit Current(Gl& gl) {
      if (!gl.makeCurrent()) throw std::runtime_error("OffscreenRenderer: OSMesaMakeCurrent failed");
    }
    ~Current() { release(); }
    Current(const Current&) = delete;
    Current& operator=(const Current&) = delete;
  };
};

namespace {

// MuJoCo resolves GL entry points once per process through the first *GetProcAddress it finds,
// looking in the global symbol scope before the list of loaded libraries. Python loads extension
// modules (and so libOSMesa) with RTLD_LOCAL; if another module had already loaded libGL (e.g. an
// OpenCV build with highgui), MuJoCo would bind GLX functions that do nothing without a GLX
// context. Promoting the already-loaded libOSMesa to the global scope makes MuJoCo pick it (the
// reference this dlopen adds is kept: libOSMesa is linked in and stays loaded anyway).
void exposeOsmesaGlobally() {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&OSMesaGetProcAddress), &info) != 0 &&
      info.dli_fname != nullptr) {
    dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
  }
}

}  // namespace

OffscreenRenderer::OffscreenRenderer(const mjModel* model, int width, int height,
                                     PixelSampling sampling)
    : model_(model), width_(width), height_(height), gl_(std::make_unique<Gl>()) {
  checkImageSize(model, width, height);
  near_ = static_cast<double>(model->vis.map.znear) * model->stat.extent;
  far_ = static_cast<double>(model->vis.map.zfar) * model->stat.extent;

  exposeOsmesaGlobally();
  gl_->context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (gl_->context == nullptr) {
    throw std::runtime_error("OffscreenRenderer: OSMesaCreateContextExt(RGBA, depth 24) failed");
  }
  gl_->window_width = model->vis.global.offwidth;
  gl_->window_height = model->vis.global.offheight;
  gl_->window_buffer.assign(static_cast<std::size_t>(4) * gl_->window_width * gl_->window_height,
                            0);
  if (!gl_->makeCurrent()) {
    gl_->destroy(false);
    throw std::runtime_error("OffscreenRenderer: OSMesaMakeCurrent failed");
  }

  mjv_defaultOption(&gl_->option);
  // Sites are markers, not surfaces: a simulated camera must not see them.
  std::fill(std::begin(gl_->option.sitegroup), std::end(gl_->option.sitegroup), 0);
  mjv_defaultPerturb(&gl_->perturb);
  mjv_defaultScene(&gl_->scene);
  mjv_makeScene(model, &gl_->scene, std::max(1000, 2 * model->ngeom));
  gl_->scene_made = true;
  mjr_defaultContext(&gl_->render_context);
  // mjr_makeContext sizes its multisample buffer from vis.quality.offsamples; a shallow copy of
  // the model struct (same arrays) carries the override without touching the caller's model.
  mjModel context_model = *model;
  if (sampling == PixelSampling::kPixelCentre) context_model.vis.quality.offsamples = 0;
  mjr_makeContext(&context_model, &gl_->render_context, mjFONTSCALE_100);
  gl_->render_context_made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &gl_->render_context);
  if (gl_->render_context.currentBuffer != mjFB_OFFSCREEN ||
      gl_->render_context.offWidth < width || gl_->render_context.offHeight < height) {
    gl_->destroy(true);
    throw std::runtime_error("OffscreenRenderer: MuJoCo could not create its offscreen framebuffer");
  }
  Gl::release();
}

OffscreenRenderer::~OffscreenRenderer() { gl_->destroy(gl_->makeCurrent()); }

void OffscreenRenderer::render(const mjData* data, mjvCamera& camera, RgbImage& rgb,
                               DepthImage* depth) {
  if (data == nullptr) throw std::invalid_argument("OffscreenRenderer: data is null");
  rgb.resize(width_, height_);
  if (depth != nullptr) depth->resize(width_, height_);

  {
    Gl::Current current(*gl_);
    // mjv_updateScene's signature takes a mutable mjData; it does not change the simulation state.
    mjv_updateScene(model_, const_cast<mjData*>(data), &gl_->option, &gl_->perturb, &camera,
                    mjCAT_STATIC | mjCAT_DYNAMIC, &gl_->scene);
    const mjrRect viewport{0, 0, width_, height_};
    mjr_setBuffer(mjFB_OFFSCREEN, &gl_->render_context);
    mjr_render(viewport, &gl_->scene, &gl_->render_context);
    mjr_readPixels(rgb.data.data(), depth != nullptr ? depth->data.data() : nullptr, viewport,
                   &gl_->render_context);
  }

  // OpenGL rows run bottom-up.
  flipRows(rgb.data.data(), height_, static_cast<std::size_t>(3) * width_);
  if (depth == nullptr) return;
  flipRows(depth->data.data(), height_, static_cast<std::size_t>(width_));
  // Window depth d in [0, 1] of a standard perspective projection → eye-space distance:
  // z = near / (1 − d · (1 − near / far)); d = 1 is the cleared background.
  const double k = 1.0 - near_ / far_;
  for (float& value : depth->data) {
    value = value >= 1.0f ? kNoDepth : static_cast<float>(near_ / (1.0 - value * k));
  }
}

#else  // ROBDVT_HAVE_OSMESA

struct OffscreenRenderer::Gl {};

OffscreenRenderer::OffscreenRenderer(const mjModel* model, int width, int height, PixelSampling)
    : model_(model), width_(width), height_(height), near_(0.0), far_(0.0) {
  checkImageSize(model, width, height);
  throw std::runtime_error(
      "OffscreenRenderer: robdvt was built without OSMesa (install libosmesa6-dev and re-run "
      "CMake)");
}

OffscreenRenderer::~OffscreenRenderer() = default;

void OffscreenRenderer::render(const mjData*, mjvCamera&, RgbImage&, DepthImage*) {
  throw std::runtime_error("OffscreenRenderer: robdvt was built without OSMesa");
}

#endif  // ROBDVT_HAVE_OSMESA

void OffscreenRenderer::renderFixedCamera(const mjData* data, const std::string& camera_name,
                                          RgbImage& rgb, DepthImage& depth) {
  mjvCamera camera;
  mjv_defaultCamera(&camera);
  camera.type = mjCAMERA_FIXED;
  camera.fixedcamid = cameraId(camera_name);
  render(data, camera, rgb, &depth);
}

void OffscreenRenderer::renderFreeCamera(const mjData* data, const Eigen::Vector3d& lookat,
                                         double distance, double azimuth_deg,
                                         double elevation_deg, RgbImage& rgb, DepthImage* depth) {
  if (!(distance > 0.0)) {
    throw std::invalid_argument("OffscreenRenderer: free camera distance must be positive");
  }
  mjvCamera camera;
  mjv_defaultCamera(&camera);
  camera.type = mjCAMERA_FREE;
  for (int i = 0; i < 3; ++i) camera.lookat[i] = lookat[i];
  camera.distance = distance;
  camera.azimuth = azimuth_deg;
  camera.elevation = elevation_deg;
  render(data, camera, rgb, depth);
}

int OffscreenRenderer::cameraId(const std::string& camera_name) const {
  const int id = mj_name2id(model_, mjOBJ_CAMERA, camera_name.c_str());
  if (id >= 0) return id;
  std::ostringstream message;
  message << "OffscreenRenderer: no camera named '" << camera_name << "' in the model (cameras:";
  for (int i = 0; i < model_->ncam; ++i) {
    const char* name = model_->names + model_->name_camadr[i];
    message << " '" << name << "'";
  }
  message << ")";
  throw std::invalid_argument(message.str());
}

Intrinsics OffscreenRenderer::intrinsicsForFovy(double fovy_deg) const {
  Intrinsics result;
  result.width = width_;
  result.height = height_;
  result.fy = 0.5 * height_ / std::tan(0.5 * fovy_deg * kPi / 180.0);
  result.fx = result.fy;
  result.cx = 0.5 * (width_ - 1);
  result.cy = 0.5 * (height_ - 1);
  return result;
}

Intrinsics OffscreenRenderer::intrinsics(const std::string& camera_name) const {
  return intrinsicsForFovy(model_->cam_fovy[cameraId(camera_name)]);
}

Intrinsics OffscreenRenderer::freeCameraIntrinsics() const {
  return intrinsicsForFovy(model_->vis.global.fovy);
}

}  // namespace robdvt
