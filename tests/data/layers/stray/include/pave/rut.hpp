// A public header named after no module (a second header of pipeline): the layer check must refuse it.
#pragma once
