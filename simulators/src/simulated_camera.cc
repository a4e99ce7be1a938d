#include "mocap/simulators/simulated_camera.h"

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <thread>

namespace mocap::simulators {
namespace {

HostTime::duration HostDuration(double seconds) {
  return std::chrono::duration_cast<HostTime::duration>(Seconds(seconds));
}

}  // namespace

SimulatedCamera::SimulatedCamera(std::shared_ptr<const SimulatedFrameSource> take, int camera,
                                 Pacing pacing, std::shared_ptr<capture::SharedEpoch> epoch)
    : capture::FrameSource(take->rig().cameras[static_cast<std::size_t>(camera)].id),
      take_(std::move(take)),
      camera_(camera),
      pacing_(pacing),
      epoch_(std::move(epoch)) {
  for (std::int64_t i = 0; i < take_->frames_total(); ++i) {
    if (take_->plan().frames[static_cast<std::size_t>(i)].camera == camera_) planned_.push_back(i);
  }
}

Status SimulatedCamera::DoOpen() { return Status::Ok(); }

Status SimulatedCamera::DoConfigure(capture::StreamConfig& config) {
  const calib::CameraModel& model = take_->rig().cameras[static_cast<std::size_t>(camera_)].model;
  const PixelFormat pixel_format = take_->options().render.format;
  // Zero sizes mean "the camera's own"; anything else must match what the
  // simulated sensor produces, as a real camera refuses modes it lacks.
  if (config.format.width_px == 0 && config.format.height_px == 0) {
    config.format.width_px = model.width_px();
    config.format.height_px = model.height_px();
    config.format.pixel_format = pixel_format;
  }
  if (config.format.width_px != model.width_px() || config.format.height_px != model.height_px() ||
      config.format.pixel_format != pixel_format) {
    return InvalidArgumentError("camera " + id().str() + ": the simulated camera delivers only " +
                                std::to_string(model.width_px()) + "x" +
                                std::to_string(model.height_px()) + " " +
                                std::string(capture::PixelFormatName(pixel_format)));
  }
  const double rate_hz = take_->options().timing.frame_rate_hz;
  if (config.frame_rate_hz != 0.0 && std::abs(config.frame_rate_hz - rate_hz) > 1e-6 * rate_hz) {
    return InvalidArgumentError("camera " + id().str() + ": the simulated take runs at " +
                                std::to_string(rate_hz) + " Hz");
  }
  config.frame_rate_hz = rate_hz;
  config.exposure_us = take_->options().timing.exposure_us;
  config.format.stride_bytes = config.format.width_px * BytesPerPixel(pixel_format);
  buffers_.assign(static_cast<std::size_t>(config.buffer_count), SimulatedFrame{});
  lent_.assign(static_cast<std::size_t>(config.buffer_count), false);
  return Status::Ok();
}

Status SimulatedCamera::DoStart() {
  if (!take_->options().render_images) {
    return FailedPreconditionError("camera " + id().str() +
                                   ": the simulated take renders no images");
  }
  next_ = 0;
  std::fill(lent_.begin(), lent_.end(), false);
  start_ = epoch_->Get();
  return Status::Ok();
}

Result<capture::Frame> SimulatedCamera::DoNext(std::chrono::nanoseconds timeout) {
  while (true) {
    if (next_ >= planned_.size()) {
      return NotFoundError("camera " + id().str() + ": end of the simulated take");
    }
    const std::int64_t index = planned_[next_];
    const SimulatedFrameTiming& timing = take_->plan().frames[static_cast<std::size_t>(index)];
    const HostTime arrival = start_ + HostDuration(timing.arrival_host_s);
    if (pacing_ == Pacing::kRealTime) {
      const HostTime deadline = HostClock::now() + timeout;
      if (arrival > deadline) {
        std::this_thread::sleep_until(deadline);
        return TimeoutError("camera " + id().str() + ": no frame within the timeout");
      }
      std::this_thread::sleep_until(arrival);
    }
    ++next_;
    int free_buffer = -1;
    for (std::size_t b = 0; b < lent_.size(); ++b) {
      if (!lent_[b]) {
        free_buffer = static_cast<int>(b);
        break;
      }
    }
    if (free_buffer < 0) {
      if (pacing_ == Pacing::kRealTime) {
        ++stats_.dropped_no_buffer;  // as a driver with no queued buffer
        continue;
      }
      --next_;
      return FailedPreconditionError("camera " + id().str() + ": all " +
                                     std::to_string(lent_.size()) +
                                     " buffers are lent out; Release frames first");
    }
    SimulatedFrame& buffer = buffers_[static_cast<std::size_t>(free_buffer)];
    take_->RenderPlanned(index, buffer);
    lent_[static_cast<std::size_t>(free_buffer)] = true;
    ++stats_.delivered;
    capture::Frame frame;
    frame.camera = camera_;
    frame.sequence = timing.sequence;
    frame.exposure_start = timing.exposure_start_sensor;
    frame.arrival = arrival;
    frame.format = config().format;
    frame.pixels = std::span<const std::uint8_t>(buffer.image.data);
    frame.buffer = free_buffer;
    return frame;
  }
}

void SimulatedCamera::DoRelease(int buffer) {
  if (buffer < static_cast<int>(lent_.size())) lent_[static_cast<std::size_t>(buffer)] = false;
}

Status SimulatedCamera::DoStop() {
  std::fill(lent_.begin(), lent_.end(), false);
  return Status::Ok();
}

void SimulatedCamera::DoClose() {}

const CameraFrameTruth& SimulatedCamera::truth(const capture::Frame& frame) const {
  MOCAP_CHECK(frame.buffer >= 0 && frame.buffer < static_cast<int>(buffers_.size()),
              "SimulatedCamera::truth: frame not from camera " + id().str());
  return buffers_[static_cast<std::size_t>(frame.buffer)].truth;
}

double SimulatedCamera::mid_exposure_host_s(const capture::Frame& frame) const {
  return buffers_[static_cast<std::size_t>(frame.buffer)].mid_exposure_host_s;
}

Result<std::vector<std::unique_ptr<SimulatedCamera>>> MakeSimulatedCameras(
    std::shared_ptr<const SimulatedFrameSource> take, Pacing pacing) {
  if (!take) return InvalidArgumentError("simulated cameras: no take");
  if (!take->options().render_images) {
    return InvalidArgumentError("simulated cameras: the take renders no images");
  }
  auto epoch = std::make_shared<capture::SharedEpoch>();
  std::vector<std::unique_ptr<SimulatedCamera>> cameras;
  for (int c = 0; c < static_cast<int>(take->rig().cameras.size()); ++c) {
    cameras.push_back(
        std::unique_ptr<SimulatedCamera>(new SimulatedCamera(take, c, pacing, epoch)));
  }
  return cameras;
}

}  // namespace mocap::simulators
