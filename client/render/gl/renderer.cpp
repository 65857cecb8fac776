#include "gl/renderer.h"

#include <algorithm>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <string>
#include <vector>

#include "gl/gl.h"
#include "scene/body_mesh.h"
#include "scene/palette.h"

namespace emotion::render {
namespace {

constexpr const char* kBodyVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_model;
uniform mat4 u_view_proj;
out vec3 v_world;
out vec3 v_normal;
void main() {
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(u_model) * a_normal;  // rotation and translation only: no inverse-transpose
  gl_Position = u_view_proj * world;
}
)";

// Soft light: a hemisphere ambient (sky above, warm floor bounce below), one broad key light with
// wrapped diffuse, a gentle specular and a rim that separates the body from the sky.
constexpr const char* kBodyFragment = R"(#version 330 core
in vec3 v_world;
in vec3 v_normal;
uniform vec4 u_colour;
uniform vec3 u_eye;
uniform vec3 u_sky;
uniform vec3 u_ground;
out vec4 o_colour;
void main() {
  vec3 n = normalize(v_normal);
  vec3 l = normalize(vec3(0.45, 0.35, 0.82));
  vec3 v = normalize(u_eye - v_world);
  float wrap = clamp((dot(n, l) + 0.35) / 1.35, 0.0, 1.0);
  vec3 ambient = mix(u_ground, u_sky, 0.5 + 0.5 * n.z) * 0.55;
  vec3 h = normalize(l + v);
  float spec = pow(max(dot(n, h), 0.0), 24.0) * 0.12;
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.18;
  vec3 c = u_colour.rgb * (ambient + 0.62 * wrap * vec3(1.0, 0.97, 0.92)) + spec + rim * u_sky;
  o_colour = vec4(c, u_colour.a);
}
)";

// The view ray's direction is linear across the screen, so the three corners' rays are worked out
// here and interpolated; the fragment shader only normalises.
constexpr const char* kSkyVertex = R"(#version 330 core
uniform mat4 u_inv_view_proj;
noperspective out vec3 v_dir;
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  vec4 near = u_inv_view_proj * vec4(p, -1.0, 1.0);
  vec4 far = u_inv_view_proj * vec4(p, 1.0, 1.0);
  v_dir = far.xyz / far.w - near.xyz / near.w;
  gl_Position = vec4(p, 1.0, 1.0);
}
)";

constexpr const char* kSkyFragment = R"(#version 330 core
noperspective in vec3 v_dir;
uniform vec3 u_top;
uniform vec3 u_horizon;
out vec4 o_colour;
void main() {
  float t = smoothstep(0.0, 0.55, normalize(v_dir).z);
  o_colour = vec4(mix(u_horizon, u_top, t), 1.0);
}
)";

constexpr const char* kFloorVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_view_proj;
out vec3 v_world;
void main() {
  v_world = a_position;
  gl_Position = u_view_proj * vec4(a_position, 1.0);
}
)";

constexpr const char* kFloorFragment = R"(#version 330 core
in vec3 v_world;
uniform vec3 u_floor;
uniform vec3 u_horizon;
uniform vec3 u_eye;
uniform vec3 u_shadows[4];  // x, y, radius
uniform int u_shadow_count;
out vec4 o_colour;
void main() {
  vec2 p = v_world.xy;
  vec2 cell = abs(fract(p / 0.5 + 0.5) - 0.5) / fwidth(p / 0.5);
  float line = 1.0 - min(min(cell.x, cell.y), 1.0);
  vec3 c = u_floor * (1.0 - 0.05 * line);
  float shade = 1.0;
  for (int i = 0; i < u_shadow_count; ++i) {
    float d = length(p - u_shadows[i].xy) / u_shadows[i].z;
    shade *= 1.0 - 0.35 * (1.0 - smoothstep(0.2, 1.0, d));
  }
  c *= shade;
  float dist = length(v_world - u_eye);
  c = mix(c, u_horizon, smoothstep(6.0, 28.0, dist));
  o_colour = vec4(c, 1.0);
}
)";

Result<GLuint> CompileShader(GLenum kind, const char* source, const char* name) {
  const GLuint shader = glCreateShader(kind);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    return Status::FailedPrecondition(std::string("shader ") + name + " does not compile: " + log);
  }
  return shader;
}

Result<GLuint> LinkProgram(const char* vertex, const char* fragment, const char* name) {
  Result<GLuint> vs = CompileShader(GL_VERTEX_SHADER, vertex, name);
  if (!vs.ok()) return vs.status();
  Result<GLuint> fs = CompileShader(GL_FRAGMENT_SHADER, fragment, name);
  if (!fs.ok()) {
    glDeleteShader(*vs);
    return fs.status();
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, *vs);
  glAttachShader(program, *fs);
  glLinkProgram(program);
  glDeleteShader(*vs);
  glDeleteShader(*fs);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetProgramInfoLog(program, sizeof log, nullptr, log);
    glDeleteProgram(program);
    return Status::FailedPrecondition(std::string("program ") + name + " does not link: " + log);
  }
  return program;
}

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei count = 0;
};

GpuMesh Upload(const MeshData& mesh) {
  GpuMesh m;
  glGenVertexArrays(1, &m.vao);
  glBindVertexArray(m.vao);
  glGenBuffers(1, &m.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, m.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.vertices.size() * sizeof(MeshVertex)),
               mesh.vertices.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &m.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
               mesh.indices.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(MeshVertex),
                        reinterpret_cast<const void*>(offsetof(MeshVertex, position)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(MeshVertex),
                        reinterpret_cast<const void*>(offsetof(MeshVertex, normal)));
  glBindVertexArray(0);
  m.count = static_cast<GLsizei>(mesh.indices.size());
  return m;
}

void Release(GpuMesh& m) {
  glDeleteBuffers(1, &m.vbo);
  glDeleteBuffers(1, &m.ibo);
  glDeleteVertexArrays(1, &m.vao);
  m = {};
}

}  // namespace

struct Renderer::Gpu {
  GLuint body = 0, sky = 0, floor = 0;
  GLuint empty_vao = 0;  // the sky's vertices come from gl_VertexID
  GpuMesh floor_mesh;
  std::array<GpuMesh, kSegmentCount> segments;

  ~Gpu() {
    glDeleteProgram(body);
    glDeleteProgram(sky);
    glDeleteProgram(floor);
    glDeleteVertexArrays(1, &empty_vao);
    Release(floor_mesh);
    for (GpuMesh& m : segments) Release(m);
  }
};

Renderer::Renderer(std::unique_ptr<Gpu> gpu) : gpu_(std::move(gpu)) {}
Renderer::~Renderer() = default;

Result<std::unique_ptr<Renderer>> Renderer::Create(const BodyDimensions& body) {
  auto gpu = std::make_unique<Gpu>();
  Result<GLuint> p = LinkProgram(kBodyVertex, kBodyFragment, "body");
  if (!p.ok()) return p.status();
  gpu->body = *p;
  p = LinkProgram(kSkyVertex, kSkyFragment, "sky");
  if (!p.ok()) return p.status();
  gpu->sky = *p;
  p = LinkProgram(kFloorVertex, kFloorFragment, "floor");
  if (!p.ok()) return p.status();
  gpu->floor = *p;
  glGenVertexArrays(1, &gpu->empty_vao);

  MeshData floor;
  const float e = 40.0f;
  for (const glm::vec2 c : {glm::vec2(-e, -e), glm::vec2(e, -e), glm::vec2(e, e), glm::vec2(-e, e)}) {
    floor.vertices.push_back({glm::vec3(c, 0.0f), glm::vec3(0.0f, 0.0f, 1.0f)});
  }
  floor.indices = {0, 1, 2, 0, 2, 3};
  gpu->floor_mesh = Upload(floor);
  const BodyMeshes meshes = BuildBodyMeshes(body);
  for (std::size_t i = 0; i < kSegmentCount; ++i) gpu->segments[i] = Upload(meshes[i]);
  return std::unique_ptr<Renderer>(new Renderer(std::move(gpu)));
}

std::string Renderer::DeviceName() {
  auto text = [](GLenum name) {
    const GLubyte* s = glGetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return text(GL_RENDERER) + ", OpenGL " + text(GL_VERSION);
}

void Renderer::Draw(const SceneFrame& frame, int width, int height) {
  Gpu& g = *gpu_;
  glViewport(0, 0, width, height);
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  glClearColor(kSkyHorizon.r, kSkyHorizon.g, kSkyHorizon.b, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  const float aspect = static_cast<float>(width) / static_cast<float>(std::max(height, 1));
  const glm::mat4 view_proj = frame.camera.Projection(aspect) * frame.camera.View();
  const glm::vec3 eye = frame.camera.Eye();

  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glUseProgram(g.floor);
  glUniformMatrix4fv(glGetUniformLocation(g.floor, "u_view_proj"), 1, GL_FALSE, glm::value_ptr(view_proj));
  glUniform3fv(glGetUniformLocation(g.floor, "u_floor"), 1, glm::value_ptr(kFloorColour));
  glUniform3fv(glGetUniformLocation(g.floor, "u_horizon"), 1, glm::value_ptr(kSkyHorizon));
  glUniform3fv(glGetUniformLocation(g.floor, "u_eye"), 1, glm::value_ptr(eye));
  std::vector<glm::vec3> shadows;
  for (const AvatarDraw& a : frame.avatars) {
    if (shadows.size() == 4) break;
    const glm::vec3 c = PoseCentre(a.placement);
    shadows.emplace_back(c.x, c.y, 0.55f);
  }
  glUniform1i(glGetUniformLocation(g.floor, "u_shadow_count"), static_cast<GLint>(shadows.size()));
  if (!shadows.empty()) {
    glUniform3fv(glGetUniformLocation(g.floor, "u_shadows"), static_cast<GLsizei>(shadows.size()),
                 glm::value_ptr(shadows[0]));
  }
  glBindVertexArray(g.floor_mesh.vao);
  glDrawElements(GL_TRIANGLES, g.floor_mesh.count, GL_UNSIGNED_INT, nullptr);

  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glUseProgram(g.body);
  glUniformMatrix4fv(glGetUniformLocation(g.body, "u_view_proj"), 1, GL_FALSE, glm::value_ptr(view_proj));
  glUniform3fv(glGetUniformLocation(g.body, "u_eye"), 1, glm::value_ptr(eye));
  glUniform3fv(glGetUniformLocation(g.body, "u_sky"), 1, glm::value_ptr(kSkyTop));
  const glm::vec3 ground = kFloorColour * 0.8f;
  glUniform3fv(glGetUniformLocation(g.body, "u_ground"), 1, glm::value_ptr(ground));
  const GLint model_at = glGetUniformLocation(g.body, "u_model");
  const GLint colour_at = glGetUniformLocation(g.body, "u_colour");
  for (const bool translucent_pass : {false, true}) {
    if (translucent_pass) {
      // The sky last among the opaque things, at the far plane: only pixels nothing else covered
      // run its shader (llvmpipe tests depth before shading).
      glDisable(GL_CULL_FACE);
      glDepthFunc(GL_LEQUAL);
      glUseProgram(g.sky);
      glUniformMatrix4fv(glGetUniformLocation(g.sky, "u_inv_view_proj"), 1, GL_FALSE,
                         glm::value_ptr(glm::inverse(view_proj)));
      glUniform3fv(glGetUniformLocation(g.sky, "u_top"), 1, glm::value_ptr(kSkyTop));
      glUniform3fv(glGetUniformLocation(g.sky, "u_horizon"), 1, glm::value_ptr(kSkyHorizon));
      glBindVertexArray(g.empty_vao);
      glDrawArrays(GL_TRIANGLES, 0, 3);
      glDepthFunc(GL_LESS);
      glEnable(GL_CULL_FACE);
      glUseProgram(g.body);
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glDepthMask(GL_FALSE);
    }
    for (const AvatarDraw& a : frame.avatars) {
      for (std::size_t i = 0; i < kSegmentCount; ++i) {
        if ((a.colours[i].a < 1.0f) != translucent_pass) continue;
        glUniformMatrix4fv(model_at, 1, GL_FALSE, glm::value_ptr(a.placement.segment_to_world[i]));
        glUniform4fv(colour_at, 1, glm::value_ptr(a.colours[i]));
        glBindVertexArray(g.segments[i].vao);
        glDrawElements(GL_TRIANGLES, g.segments[i].count, GL_UNSIGNED_INT, nullptr);
      }
    }
  }
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glBindVertexArray(0);
}

Result<std::unique_ptr<OffscreenTarget>> OffscreenTarget::Create(int width, int height, int samples) {
  std::unique_ptr<OffscreenTarget> t(new OffscreenTarget());
  t->width_ = width;
  t->height_ = height;
  GLint max_samples = 0;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  samples = std::clamp(samples, 0, static_cast<int>(max_samples));
  glGenFramebuffers(1, &t->msaa_fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, t->msaa_fbo_);
  glGenRenderbuffers(1, &t->colour_rb_);
  glBindRenderbuffer(GL_RENDERBUFFER, t->colour_rb_);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, t->colour_rb_);
  glGenRenderbuffers(1, &t->depth_rb_);
  glBindRenderbuffer(GL_RENDERBUFFER, t->depth_rb_);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH24_STENCIL8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, t->depth_rb_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    return Status::FailedPrecondition("offscreen framebuffer " + std::to_string(width) + "x" +
                                      std::to_string(height) + " is incomplete");
  }
  if (samples == 0) {
    // Nothing to resolve: the picture is read straight from the framebuffer drawn into.
    t->resolve_fbo_ = t->msaa_fbo_;
  } else {
    glGenFramebuffers(1, &t->resolve_fbo_);
    glBindFramebuffer(GL_FRAMEBUFFER, t->resolve_fbo_);
    glGenRenderbuffers(1, &t->resolve_rb_);
    glBindRenderbuffer(GL_RENDERBUFFER, t->resolve_rb_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, t->resolve_rb_);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      return Status::FailedPrecondition("resolve framebuffer is incomplete");
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return t;
}

OffscreenTarget::~OffscreenTarget() {
  glDeleteFramebuffers(1, &msaa_fbo_);
  if (resolve_fbo_ != msaa_fbo_) glDeleteFramebuffers(1, &resolve_fbo_);
  glDeleteRenderbuffers(1, &colour_rb_);
  glDeleteRenderbuffers(1, &depth_rb_);
  glDeleteRenderbuffers(1, &resolve_rb_);
}

void OffscreenTarget::Bind() { glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo_); }

void OffscreenTarget::Resolve() {
  if (resolve_fbo_ == msaa_fbo_) return;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, msaa_fbo_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo_);
  glBlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT, GL_NEAREST);
}

Image OffscreenTarget::Read() {
  Resolve();
  glBindFramebuffer(GL_READ_FRAMEBUFFER, resolve_fbo_);
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  Image image;
  image.width = width_;
  image.height = height_;
  image.rgb.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3);
  for (int y = 0; y < height_; ++y) {
    const std::size_t src_row = static_cast<std::size_t>(height_ - 1 - y);  // GL rows go bottom up
    for (int x = 0; x < width_; ++x) {
      const std::size_t s = (src_row * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x)) * 4;
      const std::size_t d = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x)) * 3;
      image.rgb[d] = rgba[s];
      image.rgb[d + 1] = rgba[s + 1];
      image.rgb[d + 2] = rgba[s + 2];
    }
  }
  return image;
}

void OffscreenTarget::Finish() {
  Resolve();
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glFinish();
}

}  // namespace emotion::render
