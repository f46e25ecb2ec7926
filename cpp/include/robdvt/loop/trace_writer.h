// Writes every tick sample to a CSV file on its own thread (draining the loop's trace queue),
// flushed every 0.5 s: a killed controller leaves a trace whose last line may be cut short.
// Columns: see header row; SI units, B frame, quaternions w, x, y, z. f is the controller's
// tared, payload-compensated F/T contact force; true_f is the simulated world's (SimulationTruth,
// "nan" on hardware): what the patient felt along z_P, for benchmarks only; phantom_* likewise
// the patient's true pose T_B_A (sim/patient_motion.h; the identity while it holds still).
#pragma once

#include <atomic>
#include <cstdio>
#include <string>
#include <thread>

#include "robdvt/loop/control_loop.h"

namespace robdvt {

class TraceWriter {
 public:
  TraceWriter(ControlLoop& loop, const std::string& path);
  ~TraceWriter();
  void start();
  // Writes what is still queued, then closes the file.
  void stop();
  std::int64_t rows() const { return rows_; }
  // A write or flush failed (disk full, file removed): rows after it may be missing.
  bool writeFailed() const { return write_failed_; }

 private:
  void run();
  void write(const TickSample& sample);

  ControlLoop::SampleQueue& samples_;
  std::string path_;
  std::FILE* file_ = nullptr;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::int64_t rows_ = 0;
  std::atomic<bool> write_failed_{false};
};

}  // namespace robdvt
