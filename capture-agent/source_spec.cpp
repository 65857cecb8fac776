#include "capture-agent/source_spec.h"

#include "capture-agent/sources/replay/replay_source.h"
#include "capture-agent/sources/sim/sim_source.h"
#include "capture-agent/sources/slimevr/slimevr_source.h"
#include "capture-agent/sources/xsens/mtb_source.h"
#include "capture-agent/sources/xsens/xsens_source.h"

namespace emotion::agent {

Result<std::unique_ptr<Source>> MakeSource(const std::string& spec, double speed) {
  if (!(speed >= 0.1 && speed <= 100)) return Status::InvalidArgument("--speed must be 0.1..100");
  const std::size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "xsens") {
    Result<XsensOptions> o = ParseXsensOptions(rest);
    if (!o.ok()) return o.status();
    return std::unique_ptr<Source>(std::make_unique<XsensSource>(*o));
  }
  if (kind == "slimevr") {
    Result<SlimeVrOptions> o =
        ParseSlimeVrOptions(colon == std::string::npos ? "" : spec.substr(colon));
    if (!o.ok()) return o.status();
    return std::unique_ptr<Source>(std::make_unique<SlimeVrSource>(*o));
  }
  if (kind == "sim") {
    Result<SimOptions> o = ParseSimOptions(rest);
    if (!o.ok()) return o.status();
    o->speed = speed;
    Result<std::unique_ptr<SimSource>> sim = SimSource::Create(*o);
    if (!sim.ok()) return sim.status();
    return std::unique_ptr<Source>(std::move(*sim));
  }
  if (kind == "replay") {
    if (rest.empty()) return Status::InvalidArgument("replay needs a file: replay:FILE");
    Result<std::unique_ptr<ReplaySource>> replay = ReplaySource::Open(rest, speed);
    if (!replay.ok()) return replay.status();
    return std::unique_ptr<Source>(std::move(*replay));
  }
  if (kind == "mtb") {
    Result<MtbOptions> o = ParseMtbOptions(rest, speed);
    if (!o.ok()) return o.status();
    Result<std::unique_ptr<MtbSource>> mtb = MtbSource::Open(*o);
    if (!mtb.ok()) return mtb.status();
    return std::unique_ptr<Source>(std::move(*mtb));
  }
  return Status::InvalidArgument(
      "unknown source '" + spec +
      "' (expected xsens:PORT, slimevr[:PORT], sim[:OPTIONS], replay:FILE or mtb:FILE)");
}

}  // namespace emotion::agent
