// Spoken prompts: espeak-ng turns text into 16-bit mono samples, which go to the sound card
// (ALSA, on a worker thread so that the frame loop never waits) or, headless, into a WAV file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "emotion/status.h"

namespace emotion::render {

struct Audio {
  int sample_rate = 22050;
  std::vector<std::int16_t> samples;  // mono
  double DurationS() const {
    return sample_rate > 0 ? static_cast<double>(samples.size()) / sample_rate : 0.0;
  }
};

// Speech synthesis with espeak-ng's English voice. espeak-ng has one global state: create one
// synthesiser per process and call it from one thread at a time (the calls are serialised).
class SpeechSynthesiser {
 public:
  static Result<std::unique_ptr<SpeechSynthesiser>> Create();
  ~SpeechSynthesiser();
  SpeechSynthesiser(const SpeechSynthesiser&) = delete;
  SpeechSynthesiser& operator=(const SpeechSynthesiser&) = delete;

  int sample_rate() const { return sample_rate_; }
  // Appends the spoken text (at most 4000 bytes are read) to `out`, at this sample rate.
  Status Speak(const std::string& text, Audio& out);

 private:
  explicit SpeechSynthesiser(int rate) : sample_rate_(rate) {}
  int sample_rate_;
};

// Where prompts go in an interactive session. Say() returns at once.
class Speaker {
 public:
  virtual ~Speaker() = default;
  virtual void Say(const std::string& text) = 0;
};

// Plays on ALSA's default device from a worker thread; prompts queue up (at most 8 waiting, the
// oldest dropped first). When there is no sound device it says so once and stays quiet.
std::unique_ptr<Speaker> OpenAlsaSpeaker(std::unique_ptr<SpeechSynthesiser> synth);

// WAV (RIFF, PCM 16-bit mono).
Status WriteWav(const std::string& path, const Audio& audio);
Result<Audio> ReadWav(const std::string& path);

// A short silence between prompts, so that they do not run together.
void AppendSilence(Audio& audio, double seconds);

}  // namespace emotion::render
