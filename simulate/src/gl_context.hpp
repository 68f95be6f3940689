#pragma once
// A headless OpenGL 4.5 core context through EGL (no window system, no surface: rendering goes to
// framebuffer objects). GL entry points are loaded with eglGetProcAddress, so nothing links
// against libGL and the same code runs on Mesa's llvmpipe and a vendor's libEGL.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

#include <string>
#include <vector>

namespace lisar::gl {

// The GL functions the renderer uses.
struct Functions {
  PFNGLGETSTRINGPROC GetString;
  PFNGLGETINTEGERVPROC GetIntegerv;
  PFNGLGETERRORPROC GetError;
  PFNGLCREATESHADERPROC CreateShader;
  PFNGLSHADERSOURCEPROC ShaderSource;
  PFNGLCOMPILESHADERPROC CompileShader;
  PFNGLGETSHADERIVPROC GetShaderiv;
  PFNGLGETSHADERINFOLOGPROC GetShaderInfoLog;
  PFNGLDELETESHADERPROC DeleteShader;
  PFNGLCREATEPROGRAMPROC CreateProgram;
  PFNGLATTACHSHADERPROC AttachShader;
  PFNGLLINKPROGRAMPROC LinkProgram;
  PFNGLGETPROGRAMIVPROC GetProgramiv;
  PFNGLGETPROGRAMINFOLOGPROC GetProgramInfoLog;
  PFNGLDELETEPROGRAMPROC DeleteProgram;
  PFNGLUSEPROGRAMPROC UseProgram;
  PFNGLGETUNIFORMLOCATIONPROC GetUniformLocation;
  PFNGLUNIFORM1IPROC Uniform1i;
  PFNGLUNIFORM1UIPROC Uniform1ui;
  PFNGLUNIFORM1FPROC Uniform1f;
  PFNGLUNIFORM3FPROC Uniform3f;
  PFNGLUNIFORMMATRIX4FVPROC UniformMatrix4fv;
  PFNGLGENVERTEXARRAYSPROC GenVertexArrays;
  PFNGLBINDVERTEXARRAYPROC BindVertexArray;
  PFNGLDELETEVERTEXARRAYSPROC DeleteVertexArrays;
  PFNGLGENBUFFERSPROC GenBuffers;
  PFNGLBINDBUFFERPROC BindBuffer;
  PFNGLBUFFERDATAPROC BufferData;
  PFNGLDELETEBUFFERSPROC DeleteBuffers;
  PFNGLENABLEVERTEXATTRIBARRAYPROC EnableVertexAttribArray;
  PFNGLVERTEXATTRIBPOINTERPROC VertexAttribPointer;
  PFNGLGENTEXTURESPROC GenTextures;
  PFNGLBINDTEXTUREPROC BindTexture;
  PFNGLTEXSTORAGE2DPROC TexStorage2D;
  PFNGLTEXPARAMETERIPROC TexParameteri;
  PFNGLDELETETEXTURESPROC DeleteTextures;
  PFNGLACTIVETEXTUREPROC ActiveTexture;
  PFNGLGENFRAMEBUFFERSPROC GenFramebuffers;
  PFNGLBINDFRAMEBUFFERPROC BindFramebuffer;
  PFNGLFRAMEBUFFERTEXTURE2DPROC FramebufferTexture2D;
  PFNGLCHECKFRAMEBUFFERSTATUSPROC CheckFramebufferStatus;
  PFNGLDRAWBUFFERSPROC DrawBuffers;
  PFNGLDELETEFRAMEBUFFERSPROC DeleteFramebuffers;
  PFNGLVIEWPORTPROC Viewport;
  PFNGLENABLEPROC Enable;
  PFNGLDISABLEPROC Disable;
  PFNGLDEPTHFUNCPROC DepthFunc;
  PFNGLDEPTHMASKPROC DepthMask;
  PFNGLCLEARBUFFERUIVPROC ClearBufferuiv;
  PFNGLCLEARBUFFERFVPROC ClearBufferfv;
  PFNGLDRAWELEMENTSPROC DrawElements;
  PFNGLREADBUFFERPROC ReadBuffer;
  PFNGLREADPIXELSPROC ReadPixels;
  PFNGLPIXELSTOREIPROC PixelStorei;
  PFNGLFINISHPROC Finish;
  PFNGLBINDBUFFERBASEPROC BindBufferBase;
  PFNGLMEMORYBARRIERPROC MemoryBarrier;
  PFNGLGETBUFFERSUBDATAPROC GetBufferSubData;
};

// Owns an EGL display connection and a current GL 4.5 core context.
class Context {
 public:
  explicit Context(int device);  // -1: automatic (see GlRendererOptions)
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  void makeCurrent();
  const Functions& gl() const { return gl_; }
  const std::string& renderer() const { return renderer_; }  // "GL_RENDERER | GL_VERSION | via"
  int maxTextureSize() const { return maxTextureSize_; }

 private:
  bool tryDisplay(EGLDisplay display, const std::string& what, std::string& why);
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  Functions gl_{};
  std::string renderer_;
  int maxTextureSize_ = 0;
};

std::vector<std::string> listDevices();

}  // namespace lisar::gl
