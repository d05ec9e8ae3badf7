#include <gtest/gtest.h>
TEST(BlenderE2E, Placeholder) {}
