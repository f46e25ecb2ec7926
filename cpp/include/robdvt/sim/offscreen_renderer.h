// Headless offscreen rendering of a MuJoCo 2.2 scene through OSMesa (software OpenGL, no display,
// no window system): RGB images and metric depth images from a named MJCF camera or from a free
// "overview" camera. Basis of the simulated RGBD camera and of the demo pictures.
//
// Units: metres, degrees where a name says `_deg`, pixels for image coordinates.
// Image layout: row-major, row 0 is the TOP of the image, column 0 its left edge.
// Camera frames: MuJoCo renders a camera looking along its local −z with +y up and +x right.
// The optical frame used by `Intrinsics` (OpenCV convention) is x right, y down, z forward, i.e.
// (x_opt, y_opt, z_opt) = (x_mj, −y_mj, −z_mj). A point at z_opt > 0 projects to
//   col = cx + fx · x_opt / z_opt,   row = cy + fy · y_opt / z_opt,
// with integer (row, col) at the centre of a pixel, and its depth pixel holds z_opt.
//
// Depth: distance along the camera's optical axis (z_opt, not the ray length) in metres, recovered
// from the 24-bit OpenGL depth buffer with the model's clip planes
// near = vis.map.znear · stat.extent, far = vis.map.zfar · stat.extent. Pixels where nothing
// was drawn (depth buffer at the far plane) hold kNoDepth, like a depth camera with no return.
//
// Threads: a renderer owns one OSMesa context, which OpenGL lets be current on one thread at a
// time. The constructor, the destructor and every render call make it current on the calling
// thread and release it before returning (leaving no OSMesa context current there), so a renderer
// may be used from any thread and several renderers may share a thread, but calls on one renderer
// must not overlap (no internal locking). Not real-time safe: a 640×480 render takes ~10–50 ms of
// software rasterisation (MuJoCo's shadow map, <visual><quality shadowsize/> default 4096, is most
// of it); run it on a sensor thread, never in the control tick. A render call does not allocate
// once its output images have the renderer's size.
//
// Built without OSMesa (ROBDVT_HAVE_OSMESA undefined), the constructor throws std::runtime_error.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <mujoco/mujoco.h>

namespace robdvt {

// Value of a depth pixel where no geometry was rendered.
constexpr float kNoDepth = 0.0f;

// RGB image, 3 bytes per pixel, row-major, top row first.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> data;  // size 3 · width · height

  void resize(int new_width, int new_height);
  const std::uint8_t* pixel(int row, int col) const { return &data[3 * (row * width + col)]; }
};

// Metric depth image (m, along the optical axis), row-major, top row first.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> data;  // size width · height

  void resize(int new_width, int new_height);
  float at(int row, int col) const { return data[row * width + col]; }
};

// Pinhole intrinsics in pixels for the optical frame described above (square pixels, symmetric
// frustum: MuJoCo 2.2 fixes the vertical field of view and derives the horizontal one from the
// image aspect ratio).
struct Intrinsics {
  int width = 0;
  int height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
};

// How pixels are sampled.
//  kPixelCentre: one sample at each pixel centre, colour and depth alike, so depth is exactly the
//    surface on the ray through the pixel centre given by `Intrinsics` (the RGBD sensor's mode).
//  kModelMultisample: the model's <visual><quality offsamples/> (MuJoCo default 4): antialiased
//    colour for pictures, but depth then comes from one sub-pixel sample (up to ~0.4 px from the
//    centre), which on steeply inclined surfaces is millimetres off the pixel-centre depth.
enum class PixelSampling { kPixelCentre, kModelMultisample };

class OffscreenRenderer {
 public:
  static constexpr int kDefaultWidth = 640;
  static constexpr int kDefaultHeight = 480;

  // `model` must outlive the renderer. width/height must not exceed the model's offscreen buffer
  // (MJCF <visual><global offwidth offheight/>, MuJoCo's default 640×480); otherwise
  // std::invalid_argument names both sizes. Throws std::runtime_error if no OSMesa context can be
  // created or MuJoCo cannot use its offscreen framebuffer.
  OffscreenRenderer(const mjModel* model, int width = kDefaultWidth, int height = kDefaultHeight,
                    PixelSampling sampling = PixelSampling::kPixelCentre);
  ~OffscreenRenderer();

  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;
  OffscreenRenderer(OffscreenRenderer&&) = delete;
  OffscreenRenderer& operator=(OffscreenRenderer&&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  double nearPlane() const { return near_; }  // m
  double farPlane() const { return far_; }    // m

  // Renders the MJCF camera `camera_name` as placed by `data` (after mj_forward / mj_kinematics
  // on the same model). `data` is only read, but MuJoCo's scene update uses its scratch stack:
  // no other thread may use `data` during the call (render from a snapshot).
  // Throws std::invalid_argument for an unknown camera name.
  void renderFixedCamera(const mjData* data, const std::string& camera_name, RgbImage& rgb,
                         DepthImage& depth);

  // Renders from a free camera orbiting `lookat` (world frame, m) at `distance` (m), azimuth and
  // elevation in degrees as in MuJoCo's viewer (elevation < 0 looks down). Field of view is the
  // model's vis.global.fovy. `depth` may be null when only the picture is wanted.
  void renderFreeCamera(const mjData* data, const Eigen::Vector3d& lookat, double distance,
                        double azimuth_deg, double elevation_deg, RgbImage& rgb, DepthImage* depth);

  // Intrinsics of MJCF camera `camera_name` (its fovy, vertical) at this renderer's image size.
  Intrinsics intrinsics(const std::string& camera_name) const;
  // Intrinsics of the free camera (vis.global.fovy) at this renderer's image size.
  Intrinsics freeCameraIntrinsics() const;

 private:
  struct Gl;  // OSMesa context and MuJoCo render state, kept out of this header

  int cameraId(const std::string& camera_name) const;
  Intrinsics intrinsicsForFovy(double fovy_deg) const;
  void render(const mjData* data, mjvCamera& camera, RgbImage& rgb, DepthImage* depth);

  const mjModel* model_;
  int width_;
  int height_;
  double near_;
  double far_;
  std::unique_ptr<Gl> gl_;
};

}  // namespace robdvt
