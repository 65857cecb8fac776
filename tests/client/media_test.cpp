// PNG and WAV files, and speech synthesis with the real espeak-ng.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>

#include "image/png.h"
#include "speech/speech.h"
#include "temp_dir.h"

using namespace emotion;
using namespace emotion::render;

TEST_CASE("a PNG written is read back pixel for pixel", "[png]") {
  Image img;
  img.width = 37;
  img.height = 21;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      img.rgb.push_back(static_cast<std::uint8_t>(x * 7));
      img.rgb.push_back(static_cast<std::uint8_t>(y * 11));
      img.rgb.push_back(static_cast<std::uint8_t>((x * y) & 0xff));
    }
  }
  testing::TempDir dir;
  REQUIRE(WritePng(dir.file("a.png"), img).ok());
  Result<Image> back = ReadPng(dir.file("a.png"));
  REQUIRE(back.ok());
  CHECK(back->width == 37);
  CHECK(back->height == 21);
  CHECK(back->rgb == img.rgb);
  CHECK(back->At(5, 3).r == 35);
  CHECK(back->At(5, 3).g == 33);
}

TEST_CASE("damaged PNGs are refused with the reason", "[png]") {
  Image img;
  img.width = img.height = 4;
  img.rgb.assign(48, 200);
  std::string bytes = EncodePng(img);
  CHECK(DecodePng(bytes).ok());
  CHECK(DecodePng("not a png").status().message().find("signature") != std::string::npos);
  std::string flipped = bytes;
  flipped[40] = static_cast<char>(flipped[40] ^ 0x10);
  CHECK(DecodePng(flipped).status().code() == ErrorCode::kCorrupt);
  CHECK_FALSE(DecodePng(bytes.substr(0, bytes.size() - 20)).ok());
  Image bad;
  bad.width = 3;
  bad.height = 3;
  CHECK(WritePng("/nonexistent/x.png", bad).code() == ErrorCode::kInvalidArgument);
}

TEST_CASE("a WAV written is read back", "[wav]") {
  Audio a;
  a.sample_rate = 16000;
  for (int i = 0; i < 1000; ++i) a.samples.push_back(static_cast<std::int16_t>(i * 30 - 15000));
  testing::TempDir dir;
  REQUIRE(WriteWav(dir.file("a.wav"), a).ok());
  Result<Audio> b = ReadWav(dir.file("a.wav"));
  REQUIRE(b.ok());
  CHECK(b->sample_rate == 16000);
  CHECK(b->samples == a.samples);
  std::ofstream(dir.file("bad.wav")) << "RIFF0000WAVEjunk";
  CHECK_FALSE(ReadWav(dir.file("bad.wav")).ok());
}

TEST_CASE("espeak-ng speaks a prompt: audible, about as long as the words", "[speech]") {
  Result<std::unique_ptr<SpeechSynthesiser>> synth = SpeechSynthesiser::Create();
  REQUIRE(synth.ok());
  Audio short_text, long_text;
  REQUIRE((*synth)->Speak("Good.", short_text).ok());
  REQUIRE((*synth)
              ->Speak("Breathe in and raise your arms over your head, gently arching your back.",
                      long_text)
              .ok());
  CHECK(long_text.DurationS() > 2.0);
  CHECK(long_text.DurationS() < 12.0);
  CHECK(long_text.DurationS() > short_text.DurationS() * 2);
  double energy = 0;
  for (std::int16_t s : long_text.samples) energy += static_cast<double>(s) * s;
  CHECK(std::sqrt(energy / static_cast<double>(long_text.samples.size())) > 300.0);
}
