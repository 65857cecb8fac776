#include "capture-agent/pose/pose_assembler.h"

#include <algorithm>

namespace emotion::agent {

PoseAssembler::PoseAssembler(SensorMap map, double silence_s, SegmentSet worn)
    : map_(std::move(map)), silence_s_(silence_s), worn_(worn), calibration_(map_.Mounting()) {
  for (const SensorMapEntry& e : map_.entries()) seg_[Index(e.segment)].sensor = e.sensor;
}

std::optional<AssembledFrame> PoseAssembler::Add(std::span<const SensorSample> samples,
                                                 bool complete, std::vector<std::string>& notices) {
  SteadyTime newest{};
  const SensorSample* newest_sample = nullptr;
  bool any = false;
  for (const SensorSample& s : samples) {
    bool assigned = false;
    const std::optional<Segment> segment = map_.Resolve(s, &assigned, worn_);
    if (!segment) {
      if (std::find(unmapped_reported_.begin(), unmapped_reported_.end(), s.sensor) ==
              unmapped_reported_.end() &&
          unmapped_reported_.size() < 64) {
        unmapped_reported_.push_back(s.sensor);
        notices.push_back("sensor " + s.sensor +
                          " is not in the sensor map; its samples are ignored");
      }
      continue;
    }
    if (!worn_.Has(*segment)) {
      if (std::find(unmapped_reported_.begin(), unmapped_reported_.end(), s.sensor) ==
              unmapped_reported_.end() &&
          unmapped_reported_.size() < 64) {
        unmapped_reported_.push_back(s.sensor);
        notices.push_back("sensor " + s.sensor + " is on the " +
                          std::string(SegmentSpokenName(*segment)) +
                          ", which --segments leaves out; its samples are ignored");
      }
      continue;
    }
    if (assigned) {
      notices.push_back(
          "sensor " + s.sensor + " -> " + std::string(SegmentName(*segment)) +
          " (no sensor map: assigned in order of arrival; `emotion-agent map` makes one)");
    }
    PerSegment& p = seg_[Index(*segment)];
    p.sensor = s.sensor;
    if (std::none_of(seg_.begin(), seg_.end(), [](const PerSegment& q) { return q.fresh; }))
      oldest_fresh_ = s.arrival;
    p.last = s.arrival;
    p.seen = true;
    p.fresh = true;
    ++p.count;
    sensors_[Index(*segment)] = s.orientation;
    if (!newest_sample || s.arrival >= newest) newest_sample = &s;
    newest = std::max(newest, s.arrival);
    any = true;
  }
  if (!any) return std::nullopt;
  bool ready = complete;
  if (!ready) {
    ready = newest - oldest_fresh_ >= max_wait;
    if (!ready) {
      ready = true;
      const auto live_since = newest - std::chrono::duration_cast<SteadyTime::duration>(
                                           std::chrono::duration<double>(silence_s_));
      for (const PerSegment& p : seg_) {
        if (p.seen && p.last >= live_since && !p.fresh) ready = false;
      }
    }
  }
  if (!ready) return std::nullopt;
  for (PerSegment& p : seg_) p.fresh = false;
  AssembledFrame f;
  Pose global = calibration_.SegmentsFromSensors(sensors_);
  CarryUnworn(worn_, global);
  f.relative = ToRelative(global);
  KeepWorn(worn_, f.relative);
  f.arrival = newest;
  f.source_time_s = newest_sample->source_time_s;
  f.clock_epoch = newest_sample->clock_epoch;
  return f;
}

void PoseAssembler::Dropped(const std::string& sensor) {
  ++dropped_total_;
  for (PerSegment& p : seg_) {
    if (p.sensor == sensor) {
      ++p.dropped;
      return;
    }
  }
  ++dropped_unattributed_;
}

void PoseAssembler::Health(const SensorHealth& health) {
  for (PerSegment& p : seg_) {
    if (p.sensor == health.sensor) {
      p.battery = health.battery;
      p.signal_dbm = health.signal_dbm;
      p.latency_ms = health.latency_ms;
      p.packet_loss = health.packet_loss;
    }
  }
}

std::vector<SensorStatus> PoseAssembler::Report(SteadyTime now, std::vector<std::string>& notices) {
  const double elapsed = last_report_ == SteadyTime{}
                             ? 1.0
                             : std::chrono::duration<double>(now - last_report_).count();
  last_report_ = now;
  std::vector<SensorStatus> out;
  for (Segment s : kAllSegments) {
    if (!worn_.Has(s)) continue;
    PerSegment& p = seg_[Index(s)];
    SensorStatus r;
    r.segment = s;
    r.sensor = p.sensor;
    r.rate_hz = elapsed > 0 ? static_cast<float>(static_cast<double>(p.count) / elapsed) : 0.f;
    r.battery = p.battery;
    r.signal_dbm = p.signal_dbm;
    r.latency_ms = p.latency_ms;
    r.packet_loss = p.packet_loss;
    r.dropped = p.dropped;
    r.silent = !p.seen || std::chrono::duration<double>(now - p.last).count() > silence_s_;
    if (r.silent && p.seen && !p.reported_silent) {
      notices.push_back("sensor " + p.sensor + " (" + std::string(SegmentSpokenName(s)) +
                        ") is silent");
    }
    if (!r.silent && p.reported_silent)
      notices.push_back("sensor " + p.sensor + " (" + std::string(SegmentSpokenName(s)) +
                        ") is back");
    p.reported_silent = r.silent && p.seen;
    p.count = 0;
    out.push_back(r);
  }
  return out;
}

}  // namespace emotion::agent
