// core.hpp of the fixture.
#pragma once
