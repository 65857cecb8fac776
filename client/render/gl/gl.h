// OpenGL 3.3 core entry points. Debian's libGL (GLVND) exports every core function, so the
// prototypes are linked directly and no loader is needed.
#pragma once

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>
