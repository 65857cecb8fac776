#include "gl/renderer.h"

#include <algorithm>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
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
uniform float u_eye_side;  // +1 with the eye above the floor, -1 below
out vec3 v_world;
out vec3 v_normal;
void main() {
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(u_model) * a_normal;  // rotation and translation only: no inverse-transpose
  // The floor hides what is on its far side; the floor is not in the depth buffer (see Draw).
  gl_ClipDistance[0] = u_eye_side * world.z;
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
  // Integer powers by multiplication: llvmpipe's pow() is an exp2(log2()) series per pixel.
  float nh = max(dot(n, h), 0.0);
  float nh3 = nh * nh * nh;
  float nh6 = nh3 * nh3;
  float nh12 = nh6 * nh6;
  float spec = nh12 * nh12 * 0.12;
  float nv = 1.0 - max(dot(n, v), 0.0);
  float rim = nv * nv * nv * 0.18;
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

// The fog (the floor mixed towards the horizon from 6 m to 28 m away) per vertex of a floor in
// 2 m squares, where it is near enough linear: per pixel it was a square root and a smoothstep.
constexpr const char* kFloorVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_view_proj;
uniform vec3 u_eye;
out vec2 v_floor;
out float v_fog;
void main() {
  v_floor = a_position.xy / 0.5;  // in grid cells
  v_fog = smoothstep(6.0, 28.0, length(a_position - u_eye));
  gl_Position = u_view_proj * vec4(a_position, 1.0);
}
)";

constexpr const char* kFloorFragment = R"(#version 330 core
in vec2 v_floor;
in float v_fog;
uniform vec3 u_floor;
uniform vec3 u_horizon;
out vec4 o_colour;
void main() {
  vec2 cell = abs(fract(v_floor + 0.5) - 0.5) / fwidth(v_floor);
  float line = 1.0 - min(min(cell.x, cell.y), 1.0);
  o_colour = vec4(mix(u_floor * (1.0 - 0.05 * line), u_horizon, v_fog), 1.0);
}
)";

// A blob shadow: a square on the floor around the body's centre whose colour is the factor the
// floor's colour is multiplied by (blending DST_COLOR, ZERO), darkest under the centre. Farther
// away the fog, which mixes the floor towards the horizon, takes the shadow with it.
constexpr const char* kShadowVertex = R"(#version 330 core
uniform mat4 u_view_proj;
uniform vec3 u_shadow;  // centre x, y and radius on the floor
out vec2 v_offset;      // from the centre, in radii
out vec3 v_world;
void main() {
  v_offset = vec2((gl_VertexID & 1) == 1 ? 1.0 : -1.0, (gl_VertexID & 2) == 2 ? 1.0 : -1.0);
  v_world = vec3(u_shadow.xy + v_offset * u_shadow.z, 0.0);
  gl_Position = u_view_proj * vec4(v_world, 1.0);
}
)";

constexpr const char* kShadowFragment = R"(#version 330 core
in vec2 v_offset;
in vec3 v_world;
uniform vec3 u_eye;
out vec4 o_colour;
void main() {
  float shade = 1.0 - 0.35 * (1.0 - smoothstep(0.2, 1.0, length(v_offset)));
  shade = mix(shade, 1.0, smoothstep(6.0, 28.0, length(v_world - u_eye)));
  o_colour = vec4(vec3(shade), 1.0);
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

// A colour picture of a target framebuffer's size, in a framebuffer of its own, copied to and
// from the target with glBlitFramebuffer. On llvmpipe such a copy is a memory copy when the two
// store their pixels alike and no flip is asked for; otherwise Mesa draws a textured square,
// which costs about as much as shading every pixel.
//
// Gallium keeps a window's framebuffer top row first and framebuffer objects bottom row first,
// so a plain copy between the window and a framebuffer object is a flip inside Mesa. For the
// window the store therefore holds its picture upside down and every copy reverses the rows:
// correct under any OpenGL (two flips), and a memory copy on Mesa. It is then also a texture
// with BGRA data, the window's byte order (an RGBA8 renderbuffer is stored RGBA).
struct PictureStore {
  GLuint fbo = 0, colour_rb = 0, colour_tex = 0, depth_rb = 0;
  int width = 0, height = 0, samples = -1;
  bool for_window = false;  // laid out for the default framebuffer, as above
  bool with_depth = false;  // a depth buffer to draw into the store with
  int generation = 0;       // counts the times it was made anew
  bool complete = false;    // the framebuffer could be made
  bool checked = false;     // a copy was tried
  bool copyable = false;    // and it worked

  ~PictureStore() { Release(); }
  void Release() {
    glDeleteFramebuffers(1, &fbo);
    glDeleteRenderbuffers(1, &colour_rb);
    glDeleteTextures(1, &colour_tex);
    glDeleteRenderbuffers(1, &depth_rb);
    fbo = colour_rb = colour_tex = depth_rb = 0;
    width = height = 0;
    samples = -1;
    complete = checked = copyable = false;
  }
  // Made anew (and empty) when `target` is not the kind it was made for; false when it cannot
  // serve `target` at all.
  bool Fit(GLuint target, int w, int h, bool depth);
  // Into `target` from the store, or the other way round. Leave `target` bound.
  bool CopyTo(GLuint target) { return Copy(fbo, target, false); }
  bool CopyFrom(GLuint target) { return Copy(target, fbo, true); }

 private:
  bool Copy(GLuint from, GLuint to, bool into_store);
};

bool PictureStore::Fit(GLuint target, int w, int h, bool depth) {
  GLint s = 0;
  glGetIntegerv(GL_SAMPLES, &s);
  const bool window = target == 0;
  if (w != width || h != height || s != samples || window != for_window || depth != with_depth) {
    Release();
    ++generation;
    width = w;
    height = h;
    samples = s;
    for_window = window;
    with_depth = depth;
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    if (for_window && samples == 0) {
      glGenTextures(1, &colour_tex);
      glBindTexture(GL_TEXTURE_2D, colour_tex);
      // Unsized RGBA: Mesa then stores the texture in the order of the data named here.
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, width, height, 0, GL_BGRA, GL_UNSIGNED_BYTE, nullptr);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glBindTexture(GL_TEXTURE_2D, 0);
      glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colour_tex, 0);
    } else {
      glGenRenderbuffers(1, &colour_rb);
      glBindRenderbuffer(GL_RENDERBUFFER, colour_rb);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_rb);
    }
    if (with_depth) {
      glGenRenderbuffers(1, &depth_rb);
      glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width,
                                       height);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
    }
    complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
    glBindFramebuffer(GL_FRAMEBUFFER, target);
  }
  return complete && (!checked || copyable);
}

bool PictureStore::Copy(GLuint from, GLuint to, bool into_store) {
  const GLuint target = into_store ? from : to;
  if (!complete || (checked && !copyable)) {
    glBindFramebuffer(GL_FRAMEBUFFER, target);
    return false;
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, from);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, to);
  if (!checked) {
    // Earlier errors out of the way (bounded: a lost context may keep reporting one).
    for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; ++i) {
    }
  }
  const GLint y0 = for_window ? height : 0;
  const GLint y1 = for_window ? 0 : height;
  if (into_store) {
    glBlitFramebuffer(0, 0, width, height, 0, y0, width, y1, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  } else {
    glBlitFramebuffer(0, y0, width, y1, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  if (!checked) {
    // A window's framebuffer may refuse the copy (a multisampled one of another format).
    checked = true;
    copyable = glGetError() == GL_NO_ERROR;
  }
  glBindFramebuffer(GL_FRAMEBUFFER, target);
  return copyable;
}

struct Renderer::Gpu {
  GLuint body = 0, sky = 0, floor = 0, shadow = 0;
  GLuint empty_vao = 0;  // the sky's and the shadows' vertices come from gl_VertexID
  GpuMesh floor_mesh;
  std::array<GpuMesh, kSegmentCount> segments;
  // The sky and the floor seen through environment_view_proj, drawn once and copied into each
  // frame until the camera or the picture changes: shading them per pixel was half of a frame's
  // processor time on llvmpipe. Only colour is copied; the bodies are clipped at the floor plane
  // instead of depth-tested against it.
  // While the camera moves (a different view every frame) the environment is drawn straight
  // into the frame instead: storing it would only add a copy.
  PictureStore environment;
  bool environment_drawn = false;
  glm::mat4 environment_view_proj{0.0f};
  glm::mat4 last_view_proj{0.0f};    // the previous frame's
  std::array<PictureStore, 2> kept;  // by Renderer::Kept

  ~Gpu() {
    glDeleteProgram(body);
    glDeleteProgram(sky);
    glDeleteProgram(floor);
    glDeleteProgram(shadow);
    glDeleteVertexArrays(1, &empty_vao);
    Release(floor_mesh);
    for (GpuMesh& m : segments) Release(m);
  }

  // The floor (depth-tested) and the sky where the floor is not, into the bound framebuffer,
  // whose colour, depth and stencil are cleared first.
  void DrawEnvironment(const glm::mat4& view_proj, const glm::vec3& eye) const;
  // The environment copied from its store into `target`; false when the camera moves or the copy
  // cannot be done (the caller then draws it directly). Leaves `target` bound.
  bool CopyEnvironment(GLuint target, int width, int height, const glm::mat4& view_proj,
                       const glm::vec3& eye);
};

void Renderer::Gpu::DrawEnvironment(const glm::mat4& view_proj, const glm::vec3& eye) const {
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glDepthMask(GL_TRUE);
  glStencilMask(0xFF);
  glClearColor(kSkyHorizon.r, kSkyHorizon.g, kSkyHorizon.b, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glUseProgram(floor);
  glUniformMatrix4fv(glGetUniformLocation(floor, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj));
  glUniform3fv(glGetUniformLocation(floor, "u_floor"), 1, glm::value_ptr(kFloorColour));
  glUniform3fv(glGetUniformLocation(floor, "u_horizon"), 1, glm::value_ptr(kSkyHorizon));
  glUniform3fv(glGetUniformLocation(floor, "u_eye"), 1, glm::value_ptr(eye));
  glBindVertexArray(floor_mesh.vao);
  glDrawElements(GL_TRIANGLES, floor_mesh.count, GL_UNSIGNED_INT, nullptr);
  // The sky after the floor, at the far plane: only pixels the floor left run its shader
  // (llvmpipe tests depth before shading).
  glDepthFunc(GL_LEQUAL);
  glUseProgram(sky);
  glUniformMatrix4fv(glGetUniformLocation(sky, "u_inv_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(glm::inverse(view_proj)));
  glUniform3fv(glGetUniformLocation(sky, "u_top"), 1, glm::value_ptr(kSkyTop));
  glUniform3fv(glGetUniformLocation(sky, "u_horizon"), 1, glm::value_ptr(kSkyHorizon));
  glBindVertexArray(empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDepthFunc(GL_LESS);
}

bool Renderer::Gpu::CopyEnvironment(GLuint target, int width, int height,
                                    const glm::mat4& view_proj, const glm::vec3& eye) {
  const bool moving = view_proj != last_view_proj;
  last_view_proj = view_proj;
  if (moving) return false;
  const int generation = environment.generation;
  if (!environment.Fit(target, width, height, true)) return false;
  if (environment.generation != generation) environment_drawn = false;
  if (!environment_drawn || environment_view_proj != view_proj) {
    glBindFramebuffer(GL_FRAMEBUFFER, environment.fbo);
    // Upside down for the window (clip space y negated), as PictureStore explains.
    const glm::mat4 flip_y = glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, -1.0f, 1.0f));
    DrawEnvironment(environment.for_window ? flip_y * view_proj : view_proj, eye);
    environment_view_proj = view_proj;
    environment_drawn = true;
  }
  return environment.CopyTo(target);
}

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
  p = LinkProgram(kShadowVertex, kShadowFragment, "shadow");
  if (!p.ok()) return p.status();
  gpu->shadow = *p;
  glGenVertexArrays(1, &gpu->empty_vao);

  MeshData floor;
  const int squares = 40;  // each way, over 80 m
  const float step = 2.0f;
  for (int j = 0; j <= squares; ++j) {
    for (int i = 0; i <= squares; ++i) {
      const glm::vec2 c =
          glm::vec2(static_cast<float>(i), static_cast<float>(j)) * step - 0.5f * step * squares;
      floor.vertices.push_back({glm::vec3(c, 0.0f), glm::vec3(0.0f, 0.0f, 1.0f)});
    }
  }
  for (int j = 0; j < squares; ++j) {
    for (int i = 0; i < squares; ++i) {
      const auto v = static_cast<std::uint32_t>(j * (squares + 1) + i);
      const auto up = v + static_cast<std::uint32_t>(squares + 1);
      floor.indices.insert(floor.indices.end(), {v, v + 1, up + 1, v, up + 1, up});
    }
  }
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
  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  glViewport(0, 0, width, height);

  const float aspect = static_cast<float>(width) / static_cast<float>(std::max(height, 1));
  const glm::mat4 view_proj = frame.camera.Projection(aspect) * frame.camera.View();
  const glm::vec3 eye = frame.camera.Eye();
  if (g.CopyEnvironment(static_cast<GLuint>(target), width, height, view_proj, eye)) {
    // Stencil too, though unused: clearing depth alone keeps the stencil bits of each pixel,
    // which llvmpipe does pixel by pixel instead of filling memory.
    glDepthMask(GL_TRUE);
    glStencilMask(0xFF);
    glClear(GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
  } else {
    g.DrawEnvironment(view_proj, eye);
  }

  // The shadows over the floor's colour, before anything stands on them.
  glDisable(GL_DEPTH_TEST);
  glDepthMask(GL_FALSE);
  glEnable(GL_BLEND);
  glBlendFunc(GL_DST_COLOR, GL_ZERO);
  glUseProgram(g.shadow);
  glUniformMatrix4fv(glGetUniformLocation(g.shadow, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj));
  glUniform3fv(glGetUniformLocation(g.shadow, "u_eye"), 1, glm::value_ptr(eye));
  const GLint shadow_at = glGetUniformLocation(g.shadow, "u_shadow");
  glBindVertexArray(g.empty_vao);
  for (const AvatarDraw& a : frame.avatars) {
    const glm::vec3 c = PoseCentre(a.placement);
    glUniform3f(shadow_at, c.x, c.y, 0.55f);
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  }

  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glEnable(GL_CLIP_DISTANCE0);
  glUseProgram(g.body);
  glUniformMatrix4fv(glGetUniformLocation(g.body, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj));
  glUniform1f(glGetUniformLocation(g.body, "u_eye_side"), eye.z >= 0.0f ? 1.0f : -1.0f);
  glUniform3fv(glGetUniformLocation(g.body, "u_eye"), 1, glm::value_ptr(eye));
  glUniform3fv(glGetUniformLocation(g.body, "u_sky"), 1, glm::value_ptr(kSkyTop));
  const glm::vec3 ground = kFloorColour * 0.8f;
  glUniform3fv(glGetUniformLocation(g.body, "u_ground"), 1, glm::value_ptr(ground));
  const GLint model_at = glGetUniformLocation(g.body, "u_model");
  const GLint colour_at = glGetUniformLocation(g.body, "u_colour");
  for (const bool translucent_pass : {false, true}) {
    if (translucent_pass) {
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
  glDisable(GL_CLIP_DISTANCE0);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glBindVertexArray(0);
}

bool Renderer::Keep(Kept what, int width, int height) {
  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  PictureStore& store = gpu_->kept[static_cast<std::size_t>(what)];
  return store.Fit(static_cast<GLuint>(target), width, height, false) &&
         store.CopyFrom(static_cast<GLuint>(target));
}

bool Renderer::ShowKept(Kept what, int width, int height) {
  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  PictureStore& store = gpu_->kept[static_cast<std::size_t>(what)];
  const int generation = store.generation;
  // Made anew, the store is empty.
  if (!store.Fit(static_cast<GLuint>(target), width, height, false) ||
      store.generation != generation) {
    return false;
  }
  glViewport(0, 0, width, height);
  return store.CopyTo(static_cast<GLuint>(target));
}

Result<std::unique_ptr<OffscreenTarget>> OffscreenTarget::Create(int width, int height,
                                                                 int samples) {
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
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                            t->depth_rb_);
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
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                              t->resolve_rb_);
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
  Image image = ReadFramebuffer(width_, height_);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return image;
}

Image ReadFramebuffer(int width, int height) {
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(width) *
                                 static_cast<std::size_t>(height) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  Image image;
  image.width = width;
  image.height = height;
  image.rgb.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
  for (int y = 0; y < height; ++y) {
    const std::size_t src_row = static_cast<std::size_t>(height - 1 - y);  // GL rows go bottom up
    for (int x = 0; x < width; ++x) {
      const std::size_t s =
          (src_row * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 4;
      const std::size_t d = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                             static_cast<std::size_t>(x)) *
                            3;
      image.rgb[d] = rgba[s];
      image.rgb[d + 1] = rgba[s + 1];
      image.rgb[d + 2] = rgba[s + 2];
    }
  }
  return image;
}

}  // namespace emotion::render
