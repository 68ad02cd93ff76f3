#include "modules/tcp/sphere_fit.h"
#include <gtest/gtest.h>
TEST(SphereFit, Placeholder) {}
