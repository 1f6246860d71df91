// A core source that reaches up into the pipeline: the layer check must refuse it.
#include "pave/pipeline.hpp"
