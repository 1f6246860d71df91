// A source of a module (io) that has no public header.
#include "pave/core.hpp"
