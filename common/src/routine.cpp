// Placeholder.
#include "emotion/routine.h"
