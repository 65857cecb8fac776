#include "speech/speech.h"

#include <alsa/asoundlib.h>
#include <espeak-ng/speak_lib.h>

#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <thread>

#include "emotion/file_read.h"
#include "emotion/mutex.h"

namespace emotion::render {
namespace {

Mutex g_espeak_mutex;                                              // espeak-ng's state is global
Audio* g_espeak_target ABSL_GUARDED_BY(g_espeak_mutex) = nullptr;  // where the callback appends

// espeak-ng calls back from within espeak_Synth, which Speak calls holding the mutex.
int CollectSamples(short* wav, int count, espeak_EVENT*) {
  g_espeak_mutex.AssertHeld();
  if (wav != nullptr && count > 0 && g_espeak_target != nullptr) {
    g_espeak_target->samples.insert(g_espeak_target->samples.end(), wav, wav + count);
  }
  return 0;  // 0: go on synthesising
}

constexpr std::size_t kMaxPromptBytes = 4000;
// A spoken cue is seconds long: a minute of 16-bit mono at 48 kHz is under 6 MB.
constexpr std::size_t kMaxWavBytes = std::size_t{64} << 20;
constexpr std::size_t kMaxQueuedPrompts = 8;

void PutU16(std::string& s, std::uint16_t v) {
  s.push_back(static_cast<char>(v & 0xff));
  s.push_back(static_cast<char>(v >> 8));
}
void PutU32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
std::uint32_t GetU32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i)
    v = v << 8 | static_cast<std::uint8_t>(s[at + static_cast<std::size_t>(i)]);
  return v;
}
std::uint16_t GetU16(const std::string& s, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<std::uint8_t>(s[at]) |
                                    static_cast<std::uint8_t>(s[at + 1]) << 8);
}

class AlsaSpeaker final : public Speaker {
 public:
  explicit AlsaSpeaker(std::unique_ptr<SpeechSynthesiser> synth)
      : synth_(std::move(synth)), worker_([this] { Run(); }) {}
  ~AlsaSpeaker() override {
    {
      MutexLock lock(mutex_);
      stop_ = true;
    }
    wake_.NotifyOne();
    worker_.join();
  }

  void Say(const std::string& text) override {
    {
      MutexLock lock(mutex_);
      if (queue_.size() == kMaxQueuedPrompts) queue_.pop_front();
      queue_.push_back(text);
    }
    wake_.NotifyOne();
  }

 private:
  void Run() {
    snd_pcm_t* pcm = nullptr;
    bool broken = false;
    for (;;) {
      std::string text;
      {
        MutexLock lock(mutex_);
        wake_.Wait(lock, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
          return stop_ || !queue_.empty();
        });
        if (stop_) break;
        text = std::move(queue_.front());
        queue_.pop_front();
      }
      if (broken) continue;
      Audio audio;
      audio.sample_rate = synth_->sample_rate();
      if (Status s = synth_->Speak(text, audio); !s.ok()) {
        std::cerr << "emotion-client: speech: " << s.message() << "\n";
        continue;
      }
      if (pcm == nullptr) {
        int rc = snd_pcm_open(&pcm, "default", SND_PCM_STREAM_PLAYBACK, 0);
        if (rc >= 0) {
          rc = snd_pcm_set_params(pcm, SND_PCM_FORMAT_S16_LE, SND_PCM_ACCESS_RW_INTERLEAVED, 1,
                                  static_cast<unsigned>(audio.sample_rate), 1, 200000);
        }
        if (rc < 0) {
          std::cerr << "emotion-client: no sound output (" << snd_strerror(rc)
                    << "); prompts stay silent\n";
          if (pcm) snd_pcm_close(pcm);
          pcm = nullptr;
          broken = true;
          continue;
        }
      }
      const std::int16_t* p = audio.samples.data();
      auto left = static_cast<snd_pcm_uframes_t>(audio.samples.size());
      while (left > 0) {
        snd_pcm_sframes_t n = snd_pcm_writei(pcm, p, left);
        if (n < 0) n = snd_pcm_recover(pcm, static_cast<int>(n), 1);
        if (n < 0) break;
        p += n;
        left -= static_cast<snd_pcm_uframes_t>(n);
      }
      snd_pcm_drain(pcm);
    }
    if (pcm) snd_pcm_close(pcm);
  }

  std::unique_ptr<SpeechSynthesiser> synth_;
  Mutex mutex_;
  CondVar wake_;
  std::deque<std::string> queue_ ABSL_GUARDED_BY(mutex_);
  bool stop_ ABSL_GUARDED_BY(mutex_) = false;
  std::thread worker_;  // last: starts after everything it uses
};

}  // namespace

Result<std::unique_ptr<SpeechSynthesiser>> SpeechSynthesiser::Create() {
  MutexLock lock(g_espeak_mutex);
  const int rate =
      espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, espeakINITIALIZE_DONT_EXIT);
  if (rate <= 0)
    return Status::FailedPrecondition("espeak-ng did not start (is espeak-ng-data installed?)");
  if (espeak_SetVoiceByName("en") != EE_OK)
    return Status::NotFound("espeak-ng has no English voice");
  espeak_SetParameter(espeakRATE, 150, 0);  // a little slower than normal: calm and clear
  espeak_SetSynthCallback(CollectSamples);
  return std::unique_ptr<SpeechSynthesiser>(new SpeechSynthesiser(rate));
}

SpeechSynthesiser::~SpeechSynthesiser() {
  MutexLock lock(g_espeak_mutex);
  espeak_Terminate();
}

Status SpeechSynthesiser::Speak(const std::string& text, Audio& out) {
  std::string bounded = text.substr(0, kMaxPromptBytes);
  MutexLock lock(g_espeak_mutex);
  out.sample_rate = sample_rate_;
  g_espeak_target = &out;
  const espeak_ERROR rc = espeak_Synth(bounded.c_str(), bounded.size() + 1, 0, POS_CHARACTER, 0,
                                       espeakCHARS_UTF8, nullptr, nullptr);
  espeak_Synchronize();
  g_espeak_target = nullptr;
  if (rc != EE_OK)
    return Status::FailedPrecondition("espeak-ng could not speak '" + bounded.substr(0, 40) + "'");
  return Status::Ok();
}

std::unique_ptr<Speaker> OpenAlsaSpeaker(std::unique_ptr<SpeechSynthesiser> synth) {
  return std::make_unique<AlsaSpeaker>(std::move(synth));
}

void AppendSilence(Audio& audio, double seconds) {
  audio.samples.insert(audio.samples.end(), static_cast<std::size_t>(seconds * audio.sample_rate),
                       0);
}

Status WriteWav(const std::string& path, const Audio& audio) {
  const auto data_bytes = static_cast<std::uint32_t>(audio.samples.size() * 2);
  std::string h = "RIFF";
  PutU32(h, 36 + data_bytes);
  h += "WAVEfmt ";
  PutU32(h, 16);
  PutU16(h, 1);  // PCM
  PutU16(h, 1);  // mono
  PutU32(h, static_cast<std::uint32_t>(audio.sample_rate));
  PutU32(h, static_cast<std::uint32_t>(audio.sample_rate) * 2);
  PutU16(h, 2);
  PutU16(h, 16);
  h += "data";
  PutU32(h, data_bytes);
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(h.data(), static_cast<std::streamsize>(h.size()));
  for (std::int16_t s : audio.samples) {
    const auto u = static_cast<std::uint16_t>(s);
    const char b[2] = {static_cast<char>(u & 0xff), static_cast<char>(u >> 8)};
    f.write(b, 2);
  }
  if (!f) return Status::Io("cannot write " + path);
  return Status::Ok();
}

Result<Audio> ReadWav(const std::string& path) {
  Result<std::string> read = ReadFileAtMost(path, kMaxWavBytes);
  if (!read.ok()) return read.status();
  const std::string& b = *read;
  if (b.size() < 12 || b.compare(0, 4, "RIFF") != 0 || b.compare(8, 4, "WAVE") != 0) {
    return Status::Corrupt(path + ": not a RIFF WAVE file");
  }
  Audio audio;
  bool have_format = false;
  std::size_t at = 12;
  while (b.size() - at >= 8) {
    std::string id = b.substr(at, 4);
    const std::uint32_t size = GetU32(b, at + 4);
    if (size > b.size() - at - 8)
      return Status::Corrupt(path + ": chunk '" + id.append("' runs past the end"));
    if (id == "fmt ") {
      if (size < 16 || GetU16(b, at + 8) != 1 || GetU16(b, at + 10) != 1 ||
          GetU16(b, at + 22) != 16) {
        return Status::Unsupported(path + ": only 16-bit mono PCM is read");
      }
      audio.sample_rate = static_cast<int>(GetU32(b, at + 12));
      have_format = true;
    } else if (id == "data") {
      if (!have_format) return Status::Corrupt(path + ": data before fmt");
      audio.samples.resize(size / 2);
      for (std::size_t i = 0; i < audio.samples.size(); ++i) {
        audio.samples[i] = static_cast<std::int16_t>(GetU16(b, at + 8 + 2 * i));
      }
      return audio;
    }
    at += 8 + size + (size & 1);
  }
  return Status::Corrupt(path + ": no data chunk");
}

}  // namespace emotion::render
