// Tank pictures: a rendered PNG shows the tanks in their team colours at their positions.
#include <gtest/gtest.h>

#include <cairo.h>
#include <fontconfig/fontconfig.h>

#include <cstdio>

#include "engine/tank/tank_render.h"
#include "tests/tank/tank_test_util.h"

namespace tp::tank {
namespace {

using namespace testing;

TEST(TankRender, TanksAppearInTheirTeamColoursWhereTheyStand) {
  auto d = make_tank();
  TankSnapshot s = d->snapshot(0);
  pose(s.tank[kBlue], 200.0, 650.0, 0.0);
  pose(s.tank[kRed], 650.0, 200.0, 0.0);
  d->restore(0, s);
  TankPainter painter(d->model());
  painter.record(d->snapshot(0));
  const std::string path = ::testing::TempDir() + "tank_render_test.png";
  painter.write_png(d->snapshot(0), "test", path);
  cairo_surface_t* img = cairo_image_surface_create_from_png(path.c_str());
  ASSERT_EQ(cairo_surface_status(img), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(img), painter.width());
  const unsigned char* px = cairo_image_surface_get_data(img);
  const int stride = cairo_image_surface_get_stride(img);
  // Offsets of the arena inside the picture: margin 60, caption band 64.
  auto rgb = [&](double x, double y, int c) {  // ARGB32 little-endian: B, G, R, A
    const int ix = static_cast<int>(x) + 60, iy = static_cast<int>(y) + 60 + 64;
    return static_cast<int>(px[iy * stride + 4 * ix + (2 - c)]);
  };
  // A point on each tank's body away from turret and barrel.
  EXPECT_GT(rgb(200 - 15, 650 + 12, 2), rgb(200 - 15, 650 + 12, 0) + 60);  // blue body
  EXPECT_GT(rgb(650 - 15, 200 + 12, 0), rgb(650 - 15, 200 + 12, 2) + 60);  // red body
  cairo_surface_destroy(img);
  std::remove(path.c_str());
  // Release Cairo's and fontconfig's process-wide font caches so leak checkers stay quiet.
  cairo_debug_reset_static_data();
  FcFini();
}

}  // namespace
}  // namespace tp::tank
