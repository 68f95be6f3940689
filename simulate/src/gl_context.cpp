#include "gl_context.hpp"

#include <algorithm>
#include <cstring>

#include "lisar/core/error.hpp"

namespace lisar::gl {

namespace {

std::string eglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default:
      return concat("EGL error 0x", std::hex, code);
  }
}

bool hasExtension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)); p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

std::vector<EGLDeviceEXT> queryDevices() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!hasExtension(client, "EGL_EXT_device_enumeration") &&
      !hasExtension(client, "EGL_EXT_device_base"))
    return {};
  auto query = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (!query) return {};
  EGLint count = 0;
  if (!query(0, nullptr, &count) || count <= 0) return {};
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
  query(count, devices.data(), &count);
  devices.resize(static_cast<std::size_t>(count));
  return devices;
}

std::string deviceName(EGLDeviceEXT device) {
  auto queryString = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
      eglGetProcAddress("eglQueryDeviceStringEXT"));
  if (!queryString) return "unnamed";
  const char* ext = queryString(device, EGL_EXTENSIONS);
  if (const char* file = hasExtension(ext, "EGL_EXT_device_drm")
                             ? queryString(device, EGL_DRM_DEVICE_FILE_EXT)
                             : nullptr)
    return file;
  if (hasExtension(ext, "EGL_MESA_device_software")) return "software (Mesa)";
  return "unnamed";
}

template <class F>
void load(F& fn, const char* name) {
  fn = reinterpret_cast<F>(eglGetProcAddress(name));
  if (!fn) throw Error(concat("OpenGL: entry point ", name, " is missing"));
}

}  // namespace

std::vector<std::string> listDevices() {
  std::vector<std::string> out;
  const auto devices = queryDevices();
  for (std::size_t i = 0; i < devices.size(); ++i)
    out.push_back(concat(i, ": ", deviceName(devices[i])));
  return out;
}

bool Context::tryDisplay(EGLDisplay display, const std::string& what, std::string& why) {
  if (display == EGL_NO_DISPLAY) {
    why +=
        concat(why.empty() ? "" : "; ", what, ": no display (", eglErrorName(eglGetError()), ")");
    return false;
  }
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) {
    why += concat(why.empty() ? "" : "; ", what, ": eglInitialize failed (",
                  eglErrorName(eglGetError()), ")");
    return false;
  }
  if (!eglBindAPI(EGL_OPENGL_API)) {
    why += concat(why.empty() ? "" : "; ", what, ": no desktop OpenGL API");
    return false;
  }
  const char* ext = eglQueryString(display, EGL_EXTENSIONS);
  if (!hasExtension(ext, "EGL_KHR_surfaceless_context")) {
    why += concat(why.empty() ? "" : "; ", what, ": no EGL_KHR_surfaceless_context");
    return false;
  }
  // A config is only needed where configless contexts are not supported.
  EGLConfig config = nullptr;
  if (!hasExtension(ext, "EGL_KHR_no_config_context") &&
      !hasExtension(ext, "EGL_MESA_configless_context")) {
    const EGLint attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE,
                                 EGL_PBUFFER_BIT, EGL_NONE};
    EGLint n = 0;
    if (!eglChooseConfig(display, attributes, &config, 1, &n) || n < 1) {
      why += concat(why.empty() ? "" : "; ", what, ": no OpenGL EGL config");
      return false;
    }
  }
  const EGLint contextAttributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                      4,
                                      EGL_CONTEXT_MINOR_VERSION,
                                      5,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                      EGL_NONE};
  EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, contextAttributes);
  if (context == EGL_NO_CONTEXT) {
    why += concat(why.empty() ? "" : "; ", what, ": no OpenGL 4.5 core context (",
                  eglErrorName(eglGetError()), ")");
    return false;
  }
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
    why += concat(why.empty() ? "" : "; ", what, ": eglMakeCurrent failed (",
                  eglErrorName(eglGetError()), ")");
    eglDestroyContext(display, context);
    return false;
  }
  display_ = display;
  context_ = context;
  renderer_ = what;
  return true;
}

Context::Context(int device) {
  std::string why;
  bool ok = false;
  const auto devices = queryDevices();
  auto platformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (device >= 0) {
    if (static_cast<std::size_t>(device) >= devices.size() || !platformDisplay)
      throw Error(concat("EGL: device ", device, " does not exist (", devices.size(),
                         " EGL devices found)"));
    ok = tryDisplay(platformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[device], nullptr),
                    concat("EGL device ", device, " (", deviceName(devices[device]), ")"), why);
  } else {
    for (std::size_t i = 0; !ok && i < devices.size() && platformDisplay; ++i)
      ok = tryDisplay(platformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr),
                      concat("EGL device ", i, " (", deviceName(devices[i]), ")"), why);
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!ok && platformDisplay && hasExtension(client, "EGL_MESA_platform_surfaceless"))
      ok = tryDisplay(platformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr),
                      "EGL surfaceless platform", why);
    if (!ok) ok = tryDisplay(eglGetDisplay(EGL_DEFAULT_DISPLAY), "EGL default display", why);
  }
  if (!ok)
    throw Error(concat("EGL: no OpenGL 4.5 core context available: ",
                       why.empty() ? "no EGL display" : why));

  // Load the entry points with the context current (some drivers require it).
  load(gl_.GetString, "glGetString");
  load(gl_.GetIntegerv, "glGetIntegerv");
  load(gl_.GetError, "glGetError");
  load(gl_.CreateShader, "glCreateShader");
  load(gl_.ShaderSource, "glShaderSource");
  load(gl_.CompileShader, "glCompileShader");
  load(gl_.GetShaderiv, "glGetShaderiv");
  load(gl_.GetShaderInfoLog, "glGetShaderInfoLog");
  load(gl_.DeleteShader, "glDeleteShader");
  load(gl_.CreateProgram, "glCreateProgram");
  load(gl_.AttachShader, "glAttachShader");
  load(gl_.LinkProgram, "glLinkProgram");
  load(gl_.GetProgramiv, "glGetProgramiv");
  load(gl_.GetProgramInfoLog, "glGetProgramInfoLog");
  load(gl_.DeleteProgram, "glDeleteProgram");
  load(gl_.UseProgram, "glUseProgram");
  load(gl_.GetUniformLocation, "glGetUniformLocation");
  load(gl_.Uniform1i, "glUniform1i");
  load(gl_.Uniform1ui, "glUniform1ui");
  load(gl_.Uniform1f, "glUniform1f");
  load(gl_.Uniform3f, "glUniform3f");
  load(gl_.UniformMatrix4fv, "glUniformMatrix4fv");
  load(gl_.GenVertexArrays, "glGenVertexArrays");
  load(gl_.BindVertexArray, "glBindVertexArray");
  load(gl_.DeleteVertexArrays, "glDeleteVertexArrays");
  load(gl_.GenBuffers, "glGenBuffers");
  load(gl_.BindBuffer, "glBindBuffer");
  load(gl_.BufferData, "glBufferData");
  load(gl_.DeleteBuffers, "glDeleteBuffers");
  load(gl_.EnableVertexAttribArray, "glEnableVertexAttribArray");
  load(gl_.VertexAttribPointer, "glVertexAttribPointer");
  load(gl_.GenTextures, "glGenTextures");
  load(gl_.BindTexture, "glBindTexture");
  load(gl_.TexStorage2D, "glTexStorage2D");
  load(gl_.TexParameteri, "glTexParameteri");
  load(gl_.DeleteTextures, "glDeleteTextures");
  load(gl_.ActiveTexture, "glActiveTexture");
  load(gl_.GenFramebuffers, "glGenFramebuffers");
  load(gl_.BindFramebuffer, "glBindFramebuffer");
  load(gl_.FramebufferTexture2D, "glFramebufferTexture2D");
  load(gl_.CheckFramebufferStatus, "glCheckFramebufferStatus");
  load(gl_.DrawBuffers, "glDrawBuffers");
  load(gl_.DeleteFramebuffers, "glDeleteFramebuffers");
  load(gl_.Viewport, "glViewport");
  load(gl_.Enable, "glEnable");
  load(gl_.Disable, "glDisable");
  load(gl_.DepthFunc, "glDepthFunc");
  load(gl_.DepthMask, "glDepthMask");
  load(gl_.ClearBufferuiv, "glClearBufferuiv");
  load(gl_.ClearBufferfv, "glClearBufferfv");
  load(gl_.DrawElements, "glDrawElements");
  load(gl_.ReadBuffer, "glReadBuffer");
  load(gl_.ReadPixels, "glReadPixels");
  load(gl_.PixelStorei, "glPixelStorei");
  load(gl_.Finish, "glFinish");
  load(gl_.BindBufferBase, "glBindBufferBase");
  load(gl_.MemoryBarrier, "glMemoryBarrier");
  load(gl_.GetBufferSubData, "glGetBufferSubData");

  GLint major = 0, minor = 0;
  gl_.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl_.GetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 45)
    throw Error(concat("OpenGL: ", renderer_, " gives version ", major, ".", minor,
                       ", 4.5 core is needed"));
  const auto str = [&](GLenum name) {
    const auto* s = reinterpret_cast<const char*>(gl_.GetString(name));
    return std::string(s ? s : "?");
  };
  renderer_ = concat(str(GL_RENDERER), " | OpenGL ", str(GL_VERSION), " | ", renderer_);
  GLint texture = 0, viewport[2] = {0, 0};
  gl_.GetIntegerv(GL_MAX_TEXTURE_SIZE, &texture);
  gl_.GetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport);
  maxTextureSize_ = std::min({texture, viewport[0], viewport[1]});
}

Context::~Context() {
  // No eglTerminate: displays are shared per device within the process.
  if (context_ != EGL_NO_CONTEXT) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
  }
}

void Context::makeCurrent() {
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
    throw Error(concat("EGL: eglMakeCurrent failed (", eglErrorName(eglGetError()), ")"));
}

}  // namespace lisar::gl
