// Top and side views of an arm episode drawn with Cairo.
#include "engine/arm/arm_render.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tp::arm {
namespace {

constexpr int kWidth = 1400, kHeight = 640, kPanelTop = 70;

// Maps world coordinates (horizontal a, vertical b) of one view into its panel.
struct View {
  double x0, y0, w, h;     // panel rectangle in pixels
  double a_min, b_min, s;  // world origin of the panel and pixels per metre
  double px(double a) const { return x0 + (a - a_min) * s; }
  double py(double b) const { return y0 + h - (b - b_min) * s; }
};

View make_view(double x0, double y0, double w, double h, double a_lo, double a_hi, double b_lo,
               double b_hi) {
  const double s = std::min(w / (a_hi - a_lo), h / (b_hi - b_lo));
  // Centre the world box in the panel.
  const double a_min = a_lo - (w / s - (a_hi - a_lo)) / 2;
  const double b_min = b_lo - (h / s - (b_hi - b_lo)) / 2;
  return {x0, y0, w, h, a_min, b_min, s};
}

void rgb(cairo_t* cr, unsigned hex, double alpha = 1.0) {
  cairo_set_source_rgba(cr, ((hex >> 16) & 255) / 255.0, ((hex >> 8) & 255) / 255.0,
                        (hex & 255) / 255.0, alpha);
}

void rect(cairo_t* cr, const View& v, double a0, double b0, double a1, double b1) {
  cairo_rectangle(cr, v.px(std::min(a0, a1)), v.py(std::max(b0, b1)), std::fabs(a1 - a0) * v.s,
                  std::fabs(b1 - b0) * v.s);
}

void text(cairo_t* cr, double x, double y, const std::string& s, double size = 14) {
  cairo_set_font_size(cr, size);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, s.c_str());
  cairo_new_path(cr);  // show_text leaves a current point that the next arc would connect to
}

// Projection of the object's 8 box corners (or the cylinder's silhouette samples) onto a view
// plane; axes picks the two world axes (0 = x, 1 = y, 2 = z). Returns their convex hull.
std::vector<std::array<double, 2>> object_outline(const ArmModel& m, const ArmFrame& f, int ax_a,
                                                  int ax_b) {
  const double w = f.obj_quat[0], x = f.obj_quat[1], y = f.obj_quat[2], z = f.obj_quat[3];
  const double R[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  std::vector<std::array<double, 3>> local;
  const Vec3& h = m.object_half;
  if (m.object_shape == ObjectShape::kBox) {
    for (int c = 0; c < 8; ++c) {
      local.push_back({(c & 1 ? 1 : -1) * h[0], (c & 2 ? 1 : -1) * h[1], (c & 4 ? 1 : -1) * h[2]});
    }
  } else {
    for (int k = 0; k < 24; ++k) {
      const double t = 2 * M_PI * k / 24;
      for (double zz : {-h[2], h[2]}) local.push_back({h[0] * std::cos(t), h[0] * std::sin(t), zz});
    }
  }
  std::vector<std::array<double, 2>> pts;
  for (const auto& p : local) {
    double wpt[3];
    for (int r = 0; r < 3; ++r)
      wpt[r] = f.obj[r] + R[r][0] * p[0] + R[r][1] * p[1] + R[r][2] * p[2];
    pts.push_back({wpt[ax_a], wpt[ax_b]});
  }
  // Monotone-chain convex hull.
  std::sort(pts.begin(), pts.end());
  std::vector<std::array<double, 2>> hull(2 * pts.size());
  size_t k = 0;
  auto cross = [](const auto& o, const auto& a, const auto& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  };
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k > 1 ? k - 1 : k);
  return hull;
}

void fill_polygon(cairo_t* cr, const View& v, const std::vector<std::array<double, 2>>& poly) {
  for (size_t i = 0; i < poly.size(); ++i) {
    if (i == 0) {
      cairo_move_to(cr, v.px(poly[i][0]), v.py(poly[i][1]));
    } else {
      cairo_line_to(cr, v.px(poly[i][0]), v.py(poly[i][1]));
    }
  }
  cairo_close_path(cr);
}

void trail(cairo_t* cr, const View& v, const std::vector<ArmFrame>& frames, int upto, bool object,
           int ax_b) {
  for (int k = 0; k <= upto; ++k) {
    const Vec3& p = object ? frames[k].obj : frames[k].grip;
    if (k == 0) {
      cairo_move_to(cr, v.px(p[0]), v.py(p[ax_b]));
    } else {
      cairo_line_to(cr, v.px(p[0]), v.py(p[ax_b]));
    }
  }
  cairo_set_line_width(cr, 2.0);
  cairo_stroke(cr);
  for (int k = 0; k <= upto; ++k) {
    const Vec3& p = object ? frames[k].obj : frames[k].grip;
    cairo_arc(cr, v.px(p[0]), v.py(p[ax_b]), 2.2, 0, 2 * M_PI);
    cairo_fill(cr);
  }
}

// One view: ax_b = 1 (top view, y up) or 2 (side view, z up).
void draw_view(cairo_t* cr, const View& v, const ArmModel& m, double threshold,
               const std::vector<ArmFrame>& frames, int upto, int ax_b) {
  const ArmFrame& f = frames[upto];
  const bool top = ax_b == 1;
  const bool object = m.task != Task::kReach;  // reach's parked object is not part of the scene
  cairo_save(cr);
  cairo_rectangle(cr, v.x0, v.y0, v.w, v.h);
  cairo_clip(cr);
  rgb(cr, 0xF7F7F4);
  cairo_rectangle(cr, v.x0, v.y0, v.w, v.h);
  cairo_fill(cr);
  // Table.
  const Vec3& tc = m.table_center;
  const Vec3& th = m.table_half;
  rgb(cr, 0xD9C7A7);
  if (top) {
    rect(cr, v, tc[0] - th[0], tc[1] - th[1], tc[0] + th[0], tc[1] + th[1]);
  } else {
    rect(cr, v, tc[0] - th[0], tc[2] - th[2], tc[0] + th[0], tc[2] + th[2]);
  }
  cairo_fill_preserve(cr);
  rgb(cr, 0x9C8462);
  cairo_set_line_width(cr, 1.5);
  cairo_stroke(cr);
  // Reach limit of the gripper (x max).
  const double reach = m.workspace_max[0];
  rgb(cr, 0xC0392B, 0.8);
  const double dash[2] = {6, 4};
  cairo_set_dash(cr, dash, 2, 0);
  cairo_move_to(cr, v.px(reach), v.y0);
  cairo_line_to(cr, v.px(reach), v.y0 + v.h);
  cairo_set_line_width(cr, 1.5);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  text(cr, v.px(reach) + 4, v.y0 + 16, "reach x max", 12);
  // Goal: the success ball (3-D distance < threshold) seen from this side.
  rgb(cr, 0x27AE60, 0.25);
  cairo_arc(cr, v.px(f.goal[0]), v.py(f.goal[ax_b]), threshold * v.s, 0, 2 * M_PI);
  cairo_fill_preserve(cr);
  rgb(cr, 0x1E8449);
  cairo_set_line_width(cr, 1.5);
  cairo_stroke(cr);
  cairo_move_to(cr, v.px(f.goal[0]) - 6, v.py(f.goal[ax_b]));
  cairo_line_to(cr, v.px(f.goal[0]) + 6, v.py(f.goal[ax_b]));
  cairo_move_to(cr, v.px(f.goal[0]), v.py(f.goal[ax_b]) - 6);
  cairo_line_to(cr, v.px(f.goal[0]), v.py(f.goal[ax_b]) + 6);
  cairo_stroke(cr);
  // Trails.
  if (object) {
    rgb(cr, 0xE67E22, 0.8);
    trail(cr, v, frames, upto, true, ax_b);
  }
  rgb(cr, 0x2E86C1, 0.8);
  trail(cr, v, frames, upto, false, ax_b);
  if (object) {
    rgb(cr, 0xD35400);
    fill_polygon(cr, v, object_outline(m, f, 0, ax_b));
    cairo_fill_preserve(cr);
    rgb(cr, 0x6E2C00);
    cairo_set_line_width(cr, 1.2);
    cairo_stroke(cr);
  }
  // Gripper: palm outline and the two fingers.
  const Vec3& g = f.grip;
  const Vec3& ph = m.palm_half;
  const Vec3& fh = m.finger_half;
  rgb(cr, 0x5D6D7E, 0.35);
  if (top) {
    rect(cr, v, g[0] - ph[0], g[1] - ph[1], g[0] + ph[0], g[1] + ph[1]);
  } else {
    const double zc = g[2] + m.palm_offset_z;
    rect(cr, v, g[0] - ph[0], zc - ph[2], g[0] + ph[0], zc + ph[2]);
  }
  cairo_fill_preserve(cr);
  rgb(cr, 0x34495E);
  cairo_set_line_width(cr, 1.2);
  cairo_stroke(cr);
  for (int k = 0; k < 2; ++k) {
    const double side = k == 0 ? 1.0 : -1.0;
    const double yc = g[1] + side * (m.finger_base_y + f.finger_q[k]);
    const double zc = g[2] + m.finger_offset_z;
    rgb(cr, 0x1B2631, 0.85);
    if (top) {
      rect(cr, v, g[0] - fh[0], yc - fh[1], g[0] + fh[0], yc + fh[1]);
    } else {
      rect(cr, v, g[0] - fh[0], zc - fh[2], g[0] + fh[0], zc + fh[2]);
    }
    cairo_fill(cr);
  }
  // Grip point.
  rgb(cr, 0xF1C40F);
  cairo_arc(cr, v.px(g[0]), v.py(g[ax_b]), 3.5, 0, 2 * M_PI);
  cairo_fill(cr);
  // Where the episode started.
  rgb(cr, 0x111111);
  cairo_set_line_width(cr, 1.2);
  for (const Vec3* p : {&frames[0].grip, &frames[0].obj}) {
    if (p == &frames[0].obj && !object) continue;
    cairo_arc(cr, v.px((*p)[0]), v.py((*p)[ax_b]), 5, 0, 2 * M_PI);
    cairo_stroke(cr);
  }
  text(cr, v.px(frames[0].grip[0]) + 7, v.py(frames[0].grip[ax_b]) - 7, "start", 11);
  cairo_restore(cr);
  // Panel frame and axis labels.
  rgb(cr, 0x555555);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, v.x0, v.y0, v.w, v.h);
  cairo_stroke(cr);
  text(cr, v.x0 + 8, v.y0 + v.h - 8, top ? "top view: x right, y up" : "side view: x right, z up",
       13);
  // Scale bar: 10 cm.
  const double bx = v.x0 + v.w - 0.1 * v.s - 14, by = v.y0 + v.h - 14;
  cairo_move_to(cr, bx, by);
  cairo_line_to(cr, bx + 0.1 * v.s, by);
  cairo_set_line_width(cr, 2.0);
  cairo_stroke(cr);
  text(cr, bx, by - 5, "10 cm", 12);
}

}  // namespace

ArmFrame capture_frame(const ArmDomain& d, int i, double reward) {
  const ArmInstances& in = d.instances();
  ArmFrame f;
  for (int k = 0; k < 3; ++k) {
    f.grip[k] = in.grip[3 * i + k];
    f.obj[k] = in.obj[3 * i + k];
    f.goal[k] = in.goal[3 * i + k];
  }
  for (int k = 0; k < 4; ++k) f.obj_quat[k] = in.obj_quat[4 * i + k];
  for (int k = 0; k < 2; ++k) f.finger_q[k] = in.finger_q[2 * i + k];
  f.distance = in.distance[i];
  f.reward = reward;
  return f;
}

void draw_arm_png(const ArmModel& m, double threshold, const std::vector<ArmFrame>& frames,
                  int upto, const std::string& title, const std::string& path) {
  upto = std::clamp(upto, 0, static_cast<int>(frames.size()) - 1);
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, kWidth, kHeight);
  cairo_t* cr = cairo_create(surface);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  rgb(cr, 0xFFFFFF);
  cairo_paint(cr);
  // World extents shown: the table plus the gripper's and object's excursions and the goal.
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = m.table_center[k] - m.table_half[k];
    hi[k] = m.table_center[k] + m.table_half[k];
  }
  const bool object = m.task != Task::kReach;
  for (const ArmFrame& f : frames) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min({lo[k], f.grip[k] - 0.07, f.goal[k] - threshold});
      hi[k] = std::max({hi[k], f.grip[k] + 0.07, f.goal[k] + threshold});
      if (object) {
        lo[k] = std::min(lo[k], f.obj[k] - 0.05);
        hi[k] = std::max(hi[k], f.obj[k] + 0.05);
      }
    }
  }
  hi[2] = std::max(hi[2], frames[upto].grip[2] + m.palm_offset_z + m.palm_half[2]);
  for (const ArmFrame& f : frames) hi[2] = std::max(hi[2], f.grip[2] + 0.14);
  const double pad = 0.03;
  const double panel_w = (kWidth - 60) / 2.0, panel_h = kHeight - kPanelTop - 20;
  // The side view shows the upper part of the table (z from 0.3) so heights stay readable.
  const View top = make_view(20, kPanelTop, panel_w, panel_h, lo[0] - pad, hi[0] + pad, lo[1] - pad,
                             hi[1] + pad);
  const View side = make_view(40 + panel_w, kPanelTop, panel_w, panel_h, lo[0] - pad, hi[0] + pad,
                              std::max(0.0, m.table_top() - 0.1), hi[2] + pad);
  draw_view(cr, top, m, threshold, frames, upto, 1);
  draw_view(cr, side, m, threshold, frames, upto, 2);
  const ArmFrame& f = frames[upto];
  rgb(cr, 0x111111);
  text(cr, 20, 28, title, 18);
  char object_z[32] = "";
  if (object) std::snprintf(object_z, sizeof object_z, "   object z %.3f", f.obj[2]);
  char line[256];
  std::snprintf(line, sizeof line,
                "step %d / %d   distance %.3f m   reward %.2f   %s%s   fingers q %.3f %.3f", upto,
                static_cast<int>(frames.size()) - 1, f.distance, f.reward,
                f.distance < threshold ? "SUCCESS (d < threshold)" : "not at goal", object_z,
                f.finger_q[0], f.finger_q[1]);
  text(cr, 20, 52, line, 14);
  // Legend.
  const double lx = kWidth - 520, ly = 22;
  const std::pair<unsigned, const char*> items[] = {{0x2E86C1, "gripper trail"},
                                                    {0xE67E22, "object trail"},
                                                    {0x27AE60, "goal (success ball)"},
                                                    {0xC0392B, "reach limit"}};
  for (int k = 0, slot = 0; k < 4; ++k) {
    if (k == 1 && !object) continue;
    rgb(cr, items[k].first);
    cairo_rectangle(cr, lx + 130 * slot, ly - 10, 14, 10);
    cairo_fill(cr);
    rgb(cr, 0x222222);
    text(cr, lx + 130 * slot + 18, ly, items[k].second, 12);
    ++slot;
  }
  cairo_destroy(cr);
  const cairo_status_t st = cairo_surface_write_to_png(surface, path.c_str());
  cairo_surface_destroy(surface);
  if (st != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error("cannot write PNG '" + path + "': " + cairo_status_to_string(st));
  }
}

}  // namespace tp::arm
