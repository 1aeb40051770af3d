// Cairo drawing of one tank game state; team colours, headings and trails chosen to read at a
// glance.
#include "engine/tank/tank_render.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

namespace tp::tank {
namespace {

constexpr int kMargin = 60;  // room around the arena: spawns sit on the walls
constexpr int kHeader = 64;  // caption band: title and the score line
constexpr double kTeam[2][3] = {{0.18, 0.42, 0.85}, {0.84, 0.25, 0.22}};
constexpr double kPi = 3.14159265358979323846;

void team_colour(cairo_t* cr, int team, double alpha) {
  cairo_set_source_rgba(cr, kTeam[team][0], kTeam[team][1], kTeam[team][2], alpha);
}

void centred_square(cairo_t* cr, double x, double y, double size) {
  cairo_rectangle(cr, x - size / 2, y - size / 2, size, size);
}

// A flag: a pole with a pennant in the team colour, the pole's foot at (x, y).
void draw_flag(cairo_t* cr, int team, double x, double y, double scale) {
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_scale(cr, scale, scale);
  cairo_set_line_width(cr, 2.0);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  cairo_move_to(cr, 0, 6);
  cairo_line_to(cr, 0, -22);
  cairo_stroke(cr);
  cairo_move_to(cr, 0, -22);
  cairo_line_to(cr, 17, -16);
  cairo_line_to(cr, 0, -10);
  cairo_close_path(cr);
  team_colour(cr, team, 1.0);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_set_line_width(cr, 1.0);
  cairo_stroke(cr);
  cairo_restore(cr);
}

}  // namespace

TankPainter::TankPainter(const TankModel& model, int trail_steps)
    : model_(model), trail_steps_(trail_steps) {}

int TankPainter::width() const {
  return static_cast<int>(model_.arena_w) + 2 * kMargin;
}
int TankPainter::height() const {
  return static_cast<int>(model_.arena_h) + 2 * kMargin + kHeader;
}

void TankPainter::record(const TankSnapshot& s) {
  for (int k = 0; k < 2; ++k) {
    trail_[k].push_back({s.tank[k].x, s.tank[k].y, !s.tank[k].dead});
    while (static_cast<int>(trail_[k].size()) > trail_steps_) trail_[k].pop_front();
  }
}

void TankPainter::clear_trails() {
  trail_[0].clear();
  trail_[1].clear();
}

void TankPainter::write_png(const TankSnapshot& s, const std::string& caption,
                            const std::string& path) const {
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width(), height()), cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> ctx(cairo_create(surface.get()),
                                                         cairo_destroy);
  cairo_t* cr = ctx.get();
  const double W = model_.arena_w, H = model_.arena_h;

  // Surroundings and caption band.
  cairo_set_source_rgb(cr, 0.17, 0.19, 0.22);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 17);
  cairo_set_source_rgb(cr, 0.95, 0.95, 0.95);
  cairo_move_to(cr, 14, 26);
  cairo_show_text(cr, caption.c_str());
  for (int k = 0; k < 2; ++k) {
    char line[128];
    std::snprintf(line, sizeof line, "%s  %d captures  %d deaths%s%s", k == kBlue ? "BLUE" : "RED",
                  s.tank[k].captures, s.tank[k].deaths, s.tank[k].carrying ? "  [has flag]" : "",
                  s.tank[k].dead ? "  [dead]" : "");
    const double c[3] = {kTeam[k][0] + (1 - kTeam[k][0]) * 0.35,
                         kTeam[k][1] + (1 - kTeam[k][1]) * 0.35,
                         kTeam[k][2] + (1 - kTeam[k][2]) * 0.35};
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_move_to(cr, 14 + k * (width() / 2.0), 52);
    cairo_show_text(cr, line);
  }

  cairo_translate(cr, kMargin, kMargin + kHeader);
  // Arena with a 100 px grid.
  cairo_rectangle(cr, 0, 0, W, H);
  cairo_set_source_rgb(cr, 0.95, 0.93, 0.87);
  cairo_fill(cr);
  cairo_set_line_width(cr, 1.0);
  cairo_set_source_rgba(cr, 0, 0, 0, 0.06);
  for (double g = 100; g < W; g += 100) cairo_move_to(cr, g, 0), cairo_line_to(cr, g, H);
  for (double g = 100; g < H; g += 100) cairo_move_to(cr, 0, g), cairo_line_to(cr, W, g);
  cairo_stroke(cr);
  cairo_set_line_width(cr, 3.0);
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_rectangle(cr, 0, 0, W, H);
  cairo_stroke(cr);

  // Bases: the square and, dashed, the 85 px capture reach of the touch rule.
  for (int k = 0; k < 2; ++k) {
    const Square& b = model_.base[k];
    centred_square(cr, b.centre.x, b.centre.y, b.size);
    team_colour(cr, k, 0.22);
    cairo_fill_preserve(cr);
    team_colour(cr, k, 0.9);
    cairo_set_line_width(cr, 2.0);
    cairo_stroke(cr);
    const double dash[] = {6.0, 6.0};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_arc(cr, b.centre.x, b.centre.y, b.size / 2 + kTankHalf + kTouchMargin, 0, 2 * kPi);
    team_colour(cr, k, 0.45);
    cairo_set_line_width(cr, 1.0);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  // Obstacles.
  for (const Square& ob : model_.obstacles) {
    centred_square(cr, ob.centre.x, ob.centre.y, ob.size);
    cairo_set_source_rgb(cr, 0.33, 0.33, 0.36);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.17);
    cairo_set_line_width(cr, 2.0);
    cairo_stroke(cr);
  }
  // Trails, fading with age and broken at deaths and respawns.
  for (int k = 0; k < 2; ++k) {
    const auto& tr = trail_[k];
    cairo_set_line_width(cr, 4.0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    for (size_t j = 1; j < tr.size(); ++j) {
      const TrailPoint &a = tr[j - 1], &b = tr[j];
      if (!a.alive || !b.alive || std::hypot(b.x - a.x, b.y - a.y) > 20) continue;
      team_colour(cr, k, 0.1 + 0.6 * static_cast<double>(j) / tr.size());
      cairo_move_to(cr, a.x, a.y);
      cairo_line_to(cr, b.x, b.y);
      cairo_stroke(cr);
    }
  }
  // Flags on the ground (carried ones are drawn on their carrier below).
  for (int k = 0; k < 2; ++k) {
    if (s.flag[k].carrier != kNoCarrier) continue;
    draw_flag(cr, k, s.flag[k].x, s.flag[k].y, 1.0);
  }
  // Tanks: rotated body, turret and barrel along the motion direction.
  for (int k = 0; k < 2; ++k) {
    const auto& t = s.tank[k];
    if (t.dead) continue;
    const double alpha = t.ghost ? 0.45 : 1.0;
    cairo_save(cr);
    cairo_translate(cr, t.x, t.y);
    cairo_rotate(cr, t.heading * kPi / 180.0);
    cairo_rectangle(cr, -kTankHalf, -kTankHalf, kTankSize, kTankSize);
    team_colour(cr, k, 0.85 * alpha);
    cairo_fill_preserve(cr);
    cairo_set_source_rgba(cr, 0.08, 0.08, 0.1, alpha);
    cairo_set_line_width(cr, 2.0);
    if (t.ghost) {
      const double dash[] = {5.0, 4.0};
      cairo_set_dash(cr, dash, 2, 0);
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    // Tracks along the body's sides.
    cairo_set_source_rgba(cr, 0.1, 0.1, 0.1, 0.6 * alpha);
    cairo_rectangle(cr, -kTankHalf, -kTankHalf, kTankSize, 7);
    cairo_rectangle(cr, -kTankHalf, kTankHalf - 7, kTankSize, 7);
    cairo_fill(cr);
    cairo_restore(cr);
    // The barrel follows dir (the true motion direction).
    cairo_set_line_width(cr, 6.0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_source_rgba(cr, 0.1, 0.1, 0.12, alpha);
    cairo_move_to(cr, t.x, t.y);
    cairo_line_to(cr, t.x + t.dir_x * 40, t.y + t.dir_y * 40);
    cairo_stroke(cr);
    cairo_arc(cr, t.x, t.y, 11, 0, 2 * kPi);
    team_colour(cr, k, alpha);
    cairo_fill_preserve(cr);
    cairo_set_source_rgba(cr, 0.05, 0.05, 0.05, alpha);
    cairo_set_line_width(cr, 1.5);
    cairo_stroke(cr);
    if (t.carrying) draw_flag(cr, 1 - k, t.x - 4, t.y - 8, 1.1);
  }
  // Bullets with a short streak behind them.
  for (int j = 0; j < s.bullet_count; ++j) {
    const auto& b = s.bullet[j];
    cairo_set_line_width(cr, 3.0);
    team_colour(cr, b.owner, 0.6);
    cairo_move_to(cr, b.x - b.dir_x * 18, b.y - b.dir_y * 18);
    cairo_line_to(cr, b.x, b.y);
    cairo_stroke(cr);
    centred_square(cr, b.x, b.y, kBulletSize + 2);
    cairo_set_source_rgb(cr, 0.05, 0.05, 0.05);
    cairo_fill(cr);
  }
  // Dead tanks: a note at their spawn.
  cairo_set_font_size(cr, 14);
  for (int k = 0; k < 2; ++k) {
    if (!s.tank[k].dead) continue;
    const Point& p = model_.spawn[k];
    const double tx = std::clamp(p.x - 40, -kMargin + 4.0, W - 80);
    const double ty = std::clamp(p.y + (k == kBlue ? 50.0 : -40.0), 16.0, H - 6);
    team_colour(cr, k, 1.0);
    cairo_move_to(cr, tx, ty);
    cairo_show_text(cr, "(dead)");
  }
  cairo_surface_flush(surface.get());
  if (cairo_surface_write_to_png(surface.get(), path.c_str()) != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error("cannot write PNG '" + path + "'");
  }
}

}  // namespace tp::tank
