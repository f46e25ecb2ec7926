#include "robdvt/loop/trace_writer.h"

#include <chrono>
#include <stdexcept>

namespace robdvt {

TraceWriter::TraceWriter(ControlLoop& loop, const std::string& path)
    : samples_(loop.attachOutput()), path_(path), file_(std::fopen(path.c_str(), "w")) {
  if (!file_) throw std::runtime_error(path + ": cannot open the trace file for writing");
  std::fprintf(file_, "t,tick,mode,phase");
  for (const char* name : {"q", "dq", "tau_cmd", "tau_J", "tau_ext"}) {
    for (int j = 1; j <= kDof; ++j) std::fprintf(file_, ",%s%d", name, j);
  }
  std::fprintf(file_,
               ",x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ref_x,ref_y,ref_z,ref_qw,ref_qx,ref_qy,ref_qz"
               ",ft_fx,ft_fy,ft_fz,ft_tx,ft_ty,ft_tz,ext_fx,ext_fy,ext_fz,ext_tx,ext_ty,ext_tz"
               ",s,f_d,f,e_f,alpha,v_f,motion_done,fault_flags,probe_speed,joint_limit_distance"
               ",probe_flipped,tick_compute_us,true_f,pedal,fi_x,fi_y,fi_z,k_e"
               ",phantom_x,phantom_y,phantom_z,phantom_qw,phantom_qx,phantom_qy,phantom_qz\n");
}

TraceWriter::~TraceWriter() {
  stop();
  if (file_) std::fclose(file_);
}

void TraceWriter::start() {
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void TraceWriter::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
  if (std::fflush(file_) != 0 || std::ferror(file_)) write_failed_ = true;
}

void TraceWriter::run() {
  // Flushed this often, so that a controller killed outright (SIGKILL) loses at most this much.
  constexpr auto kFlushPeriod = std::chrono::milliseconds(500);
  auto last_flush = std::chrono::steady_clock::now();
  TickSample sample;
  while (true) {
    const bool keep_running = running_.load();
    while (samples_.tryPop(sample)) write(sample);
    if (!keep_running) break;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_flush >= kFlushPeriod) {
      if (std::fflush(file_) != 0) write_failed_ = true;
      last_flush = now;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

void TraceWriter::write(const TickSample& s) {
  std::fprintf(file_, "%.6f,%lld,%s,%s", s.state.time, static_cast<long long>(s.tick),
               examModeName(s.status.mode), modePhaseName(s.status.phase));
  for (const Vector7d* v : {&s.state.q, &s.state.dq, &s.tau_command, &s.state.tau_J,
                            &s.state.tau_ext_hat}) {
    for (int j = 0; j < kDof; ++j) std::fprintf(file_, ",%.9g", (*v)[j]);
  }
  const auto write_pose = [this](const Pose& pose) {
    std::fprintf(file_, ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", pose.position.x(),
                 pose.position.y(), pose.position.z(), pose.orientation.w(), pose.orientation.x(),
                 pose.orientation.y(), pose.orientation.z());
  };
  write_pose(s.pose);
  for (int k = 0; k < 6; ++k) std::fprintf(file_, ",%.9g", s.twist[k]);
  write_pose(s.status.reference);
  for (int k = 0; k < 6; ++k) std::fprintf(file_, ",%.9g", s.state.ft_wrench_S[k]);
  for (int k = 0; k < 6; ++k) std::fprintf(file_, ",%.9g", s.state.O_F_ext_hat_K[k]);
  const ControllerStatus& c = s.status;
  int written = std::fprintf(
      file_, ",%.9g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%d,%.6g,%.6g,%d,%.3f,%.6g", c.s, c.f_d, c.f,
      c.e_f, c.alpha, c.v_f, c.motion_done ? 1 : 0, c.fault_flags, c.probe_speed,
      c.joint_limit_distance, c.probe_flipped ? 1 : 0, s.tick_compute_us, s.truth.contact_force);
  if (written >= 0) {
    written = std::fprintf(file_, ",%d,%.6g,%.6g,%.6g,%.6g", c.pedal_pressed ? 1 : 0,
                           c.interaction_force.x(), c.interaction_force.y(),
                           c.interaction_force.z(), c.tissue_stiffness);
  }
  if (written >= 0) {
    write_pose(s.truth.phantom_pose);
    written = std::fprintf(file_, "\n");
  }
  if (written < 0) write_failed_ = true;
  ++rows_;
}

}  // namespace robdvt
