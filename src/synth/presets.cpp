// Preset scenes: object builders (door, file cabinet, chair, refrigerator, paper, table,
// distractors) and the layouts office-tour, tabletop-static and cabinet-orbit. Sizes are typical
// catalogue dimensions (docs/synth.md), randomised per seed.
#include "random.hpp"
#include "segcat/synth.hpp"

#include <cmath>

namespace segcat::synth {
namespace {

using detail::Rng;
using Rgb = std::array<std::uint8_t, 3>;
constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d pose(double x, double y, double z, double yaw = 0.0) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(x, y, z);
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return p;
}

Part box(const std::string& name, const Eigen::Vector3d& centre, const Eigen::Vector3d& size,
         const Rgb& rgb, Texture texture = Texture::none) {
  Part p;
  p.primitive = Primitive::box;
  p.name = name;
  p.object_from_part = pose(centre.x(), centre.y(), centre.z());
  p.size = size;
  p.rgb = rgb;
  p.texture = texture;
  return p;
}

// A cylinder standing along z, or along `axis` when given (rotated from z).
Part cylinder(const std::string& name, const Eigen::Vector3d& centre, double diameter,
              double height, const Rgb& rgb,
              const Eigen::Vector3d& axis = Eigen::Vector3d::UnitZ()) {
  Part p;
  p.primitive = Primitive::cylinder;
  p.name = name;
  p.object_from_part.setIdentity();
  p.object_from_part.translation() = centre;
  p.object_from_part.linear() =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  p.size = Eigen::Vector3d(diameter, diameter, height);
  p.rgb = rgb;
  return p;
}

std::uint8_t clampByte(double v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
}

// A colour near `base`: a common brightness change plus a little per-channel variation.
Rgb vary(Rng& rng, const Rgb& base, double amount) {
  const double gain = 1.0 + amount * (2 * rng.uniform() - 1);
  Rgb out{};
  for (std::size_t c = 0; c < 3; ++c) {
    out[c] = clampByte(base[c] * gain + amount * 40 * (2 * rng.uniform() - 1));
  }
  return out;
}

double luminance(const Rgb& c) {
  return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
}

// ---- object builders (object frame: origin on the floor / wall, z up, front +y)

SceneObject makeDoor(Rng& rng) {
  static constexpr std::array<Rgb, 7> kPanels = {
      Rgb{150, 100, 60}, Rgb{172, 124, 78}, Rgb{118, 80, 50},  Rgb{160, 160, 158},
      Rgb{70, 90, 140},  Rgb{140, 50, 45},  Rgb{205, 190, 160}};
  static constexpr std::array<Rgb, 4> kFrames = {Rgb{120, 122, 128}, Rgb{232, 232, 228},
                                                 Rgb{80, 60, 45}, Rgb{60, 62, 66}};
  SceneObject o;
  o.category = kDoor;
  o.name = "door";
  const double w = rng.uniform(0.84, 0.94), h = rng.uniform(2.0, 2.1);
  const Rgb panel = vary(rng, rng.pick(kPanels), 0.08);
  const Rgb frame = vary(rng, rng.pick(kFrames), 0.05);
  const bool wooden = panel[0] > panel[2] + 40;
  o.parts.push_back(box("panel", {0, -0.008, h / 2}, {w, 0.04, h}, panel,
                        wooden ? Texture::wood : Texture::none));
  const double jamb = 0.07;
  o.parts.push_back(
      box("frame_left", {-(w / 2 + jamb / 2), 0, (h + jamb) / 2}, {jamb, 0.05, h + jamb}, frame));
  o.parts.push_back(
      box("frame_right", {w / 2 + jamb / 2, 0, (h + jamb) / 2}, {jamb, 0.05, h + jamb}, frame));
  o.parts.push_back(box("frame_top", {0, 0, h + jamb / 2}, {w + 2 * jamb, 0.05, jamb}, frame));
  // Lever handle on a round rose, on the side away from the hinges.
  const double side = rng.chance(0.5) ? 1.0 : -1.0;
  const double hx = side * (w / 2 - 0.075), hz = rng.uniform(0.98, 1.06);
  const Rgb metal = rng.chance(0.6) ? Rgb{190, 190, 192} : Rgb{50, 50, 52};
  Part rose = cylinder("handle_rose", {hx, 0.012 + 0.008, hz}, 0.055, 0.016, metal,
                       Eigen::Vector3d::UnitY());
  rose.shiny = metal[0] > 100;
  o.parts.push_back(rose);
  Part neck =
      cylinder("handle_neck", {hx, 0.012 + 0.035, hz}, 0.02, 0.04, metal, Eigen::Vector3d::UnitY());
  o.parts.push_back(neck);
  Part lever =
      box("handle_lever", {hx - side * 0.055, 0.012 + 0.06, hz}, {0.13, 0.022, 0.022}, metal);
  lever.shiny = rose.shiny;
  o.parts.push_back(lever);
  if (rng.chance(0.4)) {
    Part kick = box("kick_plate", {0, 0.0135, 0.13}, {w - 0.06, 0.003, 0.24}, {185, 185, 188});
    kick.shiny = true;
    o.parts.push_back(kick);
  }
  return o;
}

SceneObject makeFileCabinet(Rng& rng) {
  static constexpr std::array<Rgb, 5> kBodies = {
      Rgb{165, 165, 162}, Rgb{200, 190, 160}, Rgb{90, 92, 96}, Rgb{222, 222, 216}, Rgb{38, 38, 40}};
  SceneObject o;
  o.category = kFileCabinet;
  o.name = "file_cabinet";
  const int drawers = rng.integer(2, 4);
  const bool lateral = rng.chance(0.35);
  const double w = lateral ? rng.uniform(0.76, 0.92) : rng.uniform(0.38, 0.47);
  const double d = lateral ? rng.uniform(0.45, 0.5) : rng.uniform(0.6, 0.7);
  const double h = (drawers == 2 ? 0.72 : drawers == 3 ? 1.02 : 1.33) + rng.uniform(-0.03, 0.03);
  const Rgb body = vary(rng, rng.pick(kBodies), 0.05);
  const bool dark = luminance(body) < 50 && rng.chance(0.5);
  Part carcass = box("body", {0, -0.015, h / 2}, {w, d - 0.03, h}, body);
  carcass.dark = dark;
  o.parts.push_back(carcass);
  // The dark interior behind the drawer fronts shows through the gaps between them.
  Part interior;
  interior.primitive = Primitive::plane;
  interior.name = "interior";
  interior.object_from_part.setIdentity();
  interior.object_from_part.translation() = Eigen::Vector3d(0, d / 2 - 0.029, h / 2);
  interior.object_from_part.linear() =
      Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();  // normal +y
  interior.size = Eigen::Vector3d(w - 0.004, h - 0.004, 0);
  interior.rgb = {28, 28, 30};
  o.parts.push_back(interior);
  const double gap = rng.uniform(0.006, 0.01), plinth = 0.05, lip = 0.012;
  const double dh = (h - plinth - lip - (drawers - 1) * gap) / drawers;
  const Rgb handle = rng.chance(0.5) ? Rgb{185, 185, 190} : Rgb{45, 45, 48};
  for (int i = 0; i < drawers; ++i) {
    const double z0 = h - lip - (i + 1) * dh - i * gap;  // bottom of drawer i (0 = top)
    const std::string n = std::to_string(i + 1);
    Part front = box("drawer_" + n, {0, d / 2 - 0.01, z0 + dh / 2}, {w - 0.012, 0.02, dh}, body);
    front.dark = dark;
    o.parts.push_back(front);
    const double hz = z0 + dh - std::min(0.07, dh * 0.3);
    Part bar =
        box("handle_" + n, {0, d / 2 + 0.012, hz}, {std::min(0.14, w * 0.4), 0.024, 0.022}, handle);
    bar.shiny = handle[0] > 100;
    o.parts.push_back(bar);
    o.parts.push_back(
        box("label_" + n, {0, d / 2 + 0.0015, hz + 0.04}, {0.075, 0.003, 0.03}, {238, 236, 226}));
  }
  return o;
}

SceneObject makeChair(Rng& rng) {
  static constexpr std::array<Rgb, 6> kFabric = {Rgb{32, 32, 34},    Rgb{40, 62, 125},
                                                 Rgb{110, 112, 118}, Rgb{150, 40, 40},
                                                 Rgb{40, 100, 70},   Rgb{170, 130, 70}};
  SceneObject o;
  o.category = kChair;
  o.name = "chair";
  const Rgb fabric = vary(rng, rng.pick(kFabric), 0.06);
  const bool dark = luminance(fabric) < 45 && rng.chance(0.5);
  const bool office = rng.chance(0.65);
  const Rgb metal = rng.chance(0.5) ? Rgb{175, 175, 180} : Rgb{35, 35, 37};
  const double sw = rng.uniform(0.44, 0.52), sd = rng.uniform(0.42, 0.48);
  const double sh = rng.uniform(0.44, 0.5), bh = rng.uniform(0.38, 0.55);
  Part seat = box("seat", {0, 0, sh}, {sw, sd, 0.07}, fabric);
  seat.dark = dark;
  o.parts.push_back(seat);
  Part back = box("backrest", {0, 0, 0}, {sw - 0.02, 0.05, bh}, fabric);
  back.object_from_part = pose(0, -sd / 2 + 0.01, sh + 0.12 + bh / 2);
  back.object_from_part.rotate(Eigen::AngleAxisd(-0.12, Eigen::Vector3d::UnitX()));
  back.dark = dark;
  o.parts.push_back(back);
  o.parts.push_back(
      box("back_support", {0, -sd / 2 - 0.005, sh + 0.08}, {0.05, 0.03, 0.16}, metal));
  if (office) {
    o.parts.push_back(
        cylinder("column", {0, 0, (sh - 0.035 + 0.09) / 2}, 0.05, sh - 0.035 - 0.09, metal));
    const double yaw0 = rng.uniform(0, 2 * kPi / 5);
    for (int i = 0; i < 5; ++i) {
      const double a = yaw0 + i * 2 * kPi / 5;
      Part arm = box("base_" + std::to_string(i + 1), {0, 0, 0}, {0.3, 0.045, 0.035}, metal);
      arm.object_from_part = pose(0.15 * std::cos(a), 0.15 * std::sin(a), 0.075, a);
      o.parts.push_back(arm);
      o.parts.push_back(cylinder("caster_" + std::to_string(i + 1),
                                 {0.29 * std::cos(a), 0.29 * std::sin(a), 0.03}, 0.05, 0.05,
                                 {30, 30, 30}));
    }
  } else {
    for (int i = 0; i < 4; ++i) {
      const double x = (i & 1 ? 1 : -1) * (sw / 2 - 0.03), y = (i & 2 ? 1 : -1) * (sd / 2 - 0.03);
      o.parts.push_back(cylinder("leg_" + std::to_string(i + 1), {x, y, (sh - 0.035) / 2}, 0.025,
                                 sh - 0.035, metal));
    }
  }
  if (rng.chance(0.5)) {
    for (int s = -1; s <= 1; s += 2) {
      const std::string n = s < 0 ? "left" : "right";
      o.parts.push_back(box("armrest_" + n, {s * (sw / 2 + 0.035), 0.0, sh + 0.22},
                            {0.06, 0.26, 0.03}, {35, 35, 37}));
      o.parts.push_back(box("arm_support_" + n, {s * (sw / 2 + 0.035), -0.02, sh + 0.115},
                            {0.03, 0.04, 0.18}, metal));
    }
  }
  return o;
}

SceneObject makeRefrigerator(Rng& rng) {
  static constexpr std::array<Rgb, 4> kBodies = {Rgb{236, 236, 232}, Rgb{192, 192, 196},
                                                 Rgb{42, 42, 44}, Rgb{228, 218, 196}};
  SceneObject o;
  o.category = kRefrigerator;
  o.name = "refrigerator";
  const double w = rng.uniform(0.6, 0.75), d = rng.uniform(0.62, 0.7), h = rng.uniform(1.45, 1.85);
  const Rgb body = vary(rng, rng.pick(kBodies), 0.03);
  const bool shiny = body[0] < 200 || rng.chance(0.3);
  Part carcass = box("body", {0, -0.025, h / 2}, {w, d - 0.05, h}, body);
  carcass.shiny = shiny && body[0] < 200;
  o.parts.push_back(carcass);
  o.parts.push_back(box("plinth", {0, d / 2 - 0.06, 0.045}, {w - 0.04, 0.01, 0.08}, {30, 30, 30}));
  const bool two_doors = rng.chance(0.6);
  const double gap = 0.008, bottom = 0.09;
  const double hinge_side = rng.chance(0.5) ? 1.0 : -1.0;
  const Rgb handle = body[0] > 150 ? Rgb{170, 170, 175} : Rgb{200, 200, 205};
  auto addDoor = [&](const std::string& n, double z0, double z1, double handle_len,
                     bool at_bottom) {
    Part door = box(n, {0, d / 2 - 0.025, (z0 + z1) / 2}, {w, 0.05, z1 - z0}, body);
    door.shiny = shiny;
    o.parts.push_back(door);
    const double hz = at_bottom ? z1 - 0.08 - handle_len / 2 : z0 + 0.08 + handle_len / 2;
    Part bar = box(n + "_handle", {-hinge_side * (w / 2 - 0.06), d / 2 + 0.025, hz},
                   {0.025, 0.03, handle_len}, handle);
    bar.shiny = true;
    o.parts.push_back(bar);
  };
  if (two_doors) {
    const double split = bottom + (h - bottom) * rng.uniform(0.6, 0.7);
    addDoor("door_lower", bottom, split - gap / 2, 0.45, true);
    addDoor("door_upper", split + gap / 2, h, 0.22, false);
  } else {
    addDoor("door", bottom, h, 0.55, true);
  }
  return o;
}

// A sheet of paper: letter (0.216 × 0.279 m) or A4 (0.210 × 0.297 m). On a wall the origin is the
// sheet's centre on the wall surface (portrait, facing +y); on a table it lies flat at the origin.
SceneObject makePaper(Rng& rng, bool on_wall) {
  SceneObject o;
  o.category = kPaper;
  o.name = "paper";
  const bool letter = rng.chance(0.5);
  const double w = letter ? 0.216 : 0.210, h = letter ? 0.279 : 0.297;
  const Rgb white = vary(rng, Rgb{246, 246, 240}, 0.02);
  if (on_wall) {
    o.parts.push_back(box("sheet", {0, 0.001, 0}, {w, 0.002, h}, white, Texture::text));
  } else {
    o.parts.push_back(box("sheet", {0, 0, 0.00075}, {w, h, 0.0015}, white, Texture::text));
  }
  return o;
}

SceneObject makeTable(Rng& rng, double w, double d) {
  static constexpr std::array<Rgb, 4> kTops = {Rgb{185, 140, 95}, Rgb{230, 228, 220},
                                               Rgb{150, 150, 148}, Rgb{120, 85, 55}};
  SceneObject o;
  o.category = kTable;
  o.name = "table";
  const double h = rng.uniform(0.72, 0.76);
  const Rgb top = vary(rng, rng.pick(kTops), 0.04);
  o.parts.push_back(box("top", {0, 0, h - 0.015}, {w, d, 0.03}, top,
                        top[0] > top[2] + 40 ? Texture::wood : Texture::none));
  const Rgb leg = rng.chance(0.5) ? Rgb{60, 60, 64} : Rgb{180, 180, 184};
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1 ? 1 : -1) * (w / 2 - 0.05), y = (i & 2 ? 1 : -1) * (d / 2 - 0.05);
    o.parts.push_back(
        box("leg_" + std::to_string(i + 1), {x, y, (h - 0.03) / 2}, {0.05, 0.05, h - 0.03}, leg));
  }
  return o;
}

SceneObject makeCardboardBox(Rng& rng) {
  SceneObject o;
  o.category = kDistractor;
  o.name = "box";
  const double w = rng.uniform(0.25, 0.6), d = rng.uniform(0.25, 0.5), h = rng.uniform(0.2, 0.5);
  const Rgb c = rng.chance(0.7)
                    ? vary(rng, Rgb{172, 132, 88}, 0.08)
                    : Rgb{clampByte(rng.uniform(40, 220)), clampByte(rng.uniform(40, 220)),
                          clampByte(rng.uniform(40, 220))};
  o.parts.push_back(
      box("box", {0, 0, h / 2}, {w, d, h}, c, rng.chance(0.3) ? Texture::poster : Texture::none));
  return o;
}

SceneObject makePoster(Rng& rng) {
  SceneObject o;
  o.category = kDistractor;
  o.name = "poster";
  const double w = rng.uniform(0.5, 0.8), h = rng.uniform(0.6, 1.0);
  const Rgb c = {clampByte(rng.uniform(60, 230)), clampByte(rng.uniform(60, 230)),
                 clampByte(rng.uniform(60, 230))};
  o.parts.push_back(box("poster", {0, 0.002, 0}, {w, 0.004, h}, c, Texture::poster));
  return o;
}

SceneObject makeBin(Rng& rng) {
  SceneObject o;
  o.category = kDistractor;
  o.name = "bin";
  const double dia = rng.uniform(0.28, 0.36), h = rng.uniform(0.32, 0.42);
  o.parts.push_back(cylinder("bin", {0, 0, h / 2}, dia, h, vary(rng, Rgb{70, 90, 110}, 0.2)));
  return o;
}

// ---- structure

struct Structure {
  Rgb wall, floor, ceiling;
};

void addSlab(Scene& scene, const std::string& name, const Eigen::Vector3d& lo,
             const Eigen::Vector3d& hi, const Rgb& rgb, Texture texture) {
  SceneObject o;
  o.category = kBackground;
  o.name = name;
  o.world_from_object = pose(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), lo.z());
  o.parts.push_back(box(name, {0, 0, 0.5 * (hi.z() - lo.z())}, hi - lo, rgb, texture));
  scene.add(std::move(o));
}

// A wall segment between two floor points (axis-aligned), 0.1 m thick, outside of the given side.
void addWallX(Scene& scene, const std::string& name, double x0, double x1, double y_face,
              double outward, double height, const Rgb& rgb) {
  addSlab(scene, name, {x0, std::min(y_face, y_face + outward * 0.1), 0},
          {x1, std::max(y_face, y_face + outward * 0.1), height}, rgb, Texture::speckle);
}
void addWallY(Scene& scene, const std::string& name, double y0, double y1, double x_face,
              double outward, double height, const Rgb& rgb) {
  addSlab(scene, name, {std::min(x_face, x_face + outward * 0.1), y0, 0},
          {std::max(x_face, x_face + outward * 0.1), y1, height}, rgb, Texture::speckle);
}

Structure pickStructure(Rng& rng) {
  static constexpr std::array<Rgb, 5> kWalls = {Rgb{226, 222, 210}, Rgb{214, 214, 212},
                                                Rgb{202, 212, 192}, Rgb{232, 220, 198},
                                                Rgb{196, 206, 218}};
  static constexpr std::array<Rgb, 4> kFloors = {Rgb{150, 146, 138}, Rgb{110, 112, 118},
                                                 Rgb{170, 160, 140}, Rgb{95, 105, 100}};
  return {vary(rng, rng.pick(kWalls), 0.03), vary(rng, rng.pick(kFloors), 0.05),
          vary(rng, Rgb{236, 236, 232}, 0.02)};
}

// A square room centred on the origin: floor, ceiling and four walls, `half` m from the centre.
void addSquareRoom(Scene& scene, double half, double height, const Structure& st, Texture floor) {
  addSlab(scene, "floor", {-half, -half, -0.1}, {half, half, 0}, st.floor, floor);
  addSlab(scene, "ceiling", {-half, -half, height}, {half, half, height + 0.1}, st.ceiling,
          Texture::speckle);
  addWallX(scene, "wall_south", -half, half, -half, -1, height, st.wall);
  addWallX(scene, "wall_north", -half, half, half, +1, height, st.wall);
  addWallY(scene, "wall_west", -half, half, -half, -1, height, st.wall);
  addWallY(scene, "wall_east", -half, half, half, +1, height, st.wall);
}

// Places `o` with its front facing away from a wall. side: 0 = wall at y = face facing +y,
// 1 = wall at y = face facing −y, 2 = wall at x = face facing +x, 3 = facing −x.
void placeAtWall(Scene& scene, SceneObject o, int side, double face, double along, double z,
                 double standoff) {
  double depth = 0;
  for (const Part& p : o.parts) depth = std::max(depth, p.size.y());
  (void)depth;
  static constexpr std::array<double, 4> kYaw = {0, kPi, -kPi / 2, kPi / 2};
  const double yaw = kYaw[static_cast<std::size_t>(side)];
  const Eigen::Vector2d normal(-std::sin(yaw), std::cos(yaw));  // object +y in the world
  Eigen::Vector2d at = side < 2 ? Eigen::Vector2d(along, face) : Eigen::Vector2d(face, along);
  at += standoff * normal;
  o.world_from_object = pose(at.x(), at.y(), z, yaw);
  scene.add(std::move(o));
}

// Half the depth of a free-standing object (distance from its origin to its back).
double halfDepth(const SceneObject& o) {
  SceneObject tmp = o;
  Scene s;
  return -s.add(std::move(tmp)).bbox_min.y();
}

void addLight(Scene& scene, Rng& rng, double x, double y, double z) {
  scene.lights.push_back({{x, y, z}, rng.uniform(0.8, 1.1), rng.uniform(2.2, 3.0)});
}

// Fisher–Yates with our Rng (std::shuffle's algorithm is not specified).
template <class T>
void shuffle(std::vector<T>& items, Rng& rng) {
  for (std::size_t i = items.size(); i > 1; --i) {
    std::swap(items[i - 1],
              items[static_cast<std::size_t>(rng.integer(0, static_cast<int>(i) - 1))]);
  }
}

enum class Kind { door, cabinet, chair, fridge, poster, box, bin };

// Puts one object of `kind` against a wall slot.
void addAtWall(Scene& scene, Rng& rng, Kind kind, int side, double face, double along) {
  switch (kind) {
    case Kind::door:
      placeAtWall(scene, makeDoor(rng), side, face, along, 0, 0.0);
      break;
    case Kind::cabinet: {
      SceneObject o = makeFileCabinet(rng);
      const double back = halfDepth(o);
      placeAtWall(scene, std::move(o), side, face, along, 0, back + 0.02);
      break;
    }
    case Kind::fridge: {
      SceneObject o = makeRefrigerator(rng);
      const double back = halfDepth(o);
      placeAtWall(scene, std::move(o), side, face, along, 0, back + 0.03);
      break;
    }
    case Kind::chair: {
      SceneObject o = makeChair(rng);
      const double back = halfDepth(o);
      o.world_from_object = Eigen::Isometry3d::Identity();
      static constexpr std::array<double, 4> kYaw = {0, kPi, -kPi / 2, kPi / 2};
      const double yaw = kYaw[static_cast<std::size_t>(side)] + rng.uniform(-0.4, 0.4);
      const double off = back + 0.12;
      const double yw = kYaw[static_cast<std::size_t>(side)];
      const Eigen::Vector2d normal(-std::sin(yw), std::cos(yw));
      Eigen::Vector2d at = side < 2 ? Eigen::Vector2d(along, face) : Eigen::Vector2d(face, along);
      at += off * normal;
      o.world_from_object = pose(at.x(), at.y(), 0, yaw);
      scene.add(std::move(o));
      break;
    }
    case Kind::poster:
      placeAtWall(scene, makePoster(rng), side, face, along, rng.uniform(1.35, 1.6), 0);
      break;
    case Kind::box: {
      SceneObject o = makeCardboardBox(rng);
      const double back = halfDepth(o);
      placeAtWall(scene, std::move(o), side, face, along, 0, back + 0.05);
      break;
    }
    case Kind::bin: {
      SceneObject o = makeBin(rng);
      placeAtWall(scene, std::move(o), side, face, along, 0, 0.25);
      break;
    }
  }
}

void addPaperOnWall(Scene& scene, Rng& rng, int side, double face, double along) {
  placeAtWall(scene, makePaper(rng, true), side, face, along, rng.uniform(1.3, 1.6), 0);
}

// Puts papers (and maybe a box) on a table top.
void dressTable(Scene& scene, Rng& rng, const SceneObject& table, int papers) {
  const Eigen::Vector3d size = table.size();
  const double top = table.bbox_max.z();
  for (int i = 0; i < papers; ++i) {
    SceneObject p = makePaper(rng, false);
    const double x = (i + 0.5) / papers * (size.x() - 0.4) - (size.x() - 0.4) / 2;
    const double y = rng.uniform(-0.12, 0.12) * size.y();
    Eigen::Isometry3d local = pose(x + rng.uniform(-0.05, 0.05), y, top, rng.uniform(-0.5, 0.5));
    p.world_from_object = table.world_from_object * local;
    scene.add(std::move(p));
  }
}

// ---- presets

Scene officeTour(std::uint32_t seed) {
  Rng rng(seed);
  Scene scene;
  scene.name = "office-tour";
  scene.seed = seed;
  scene.ambient = rng.uniform(0.28, 0.38);
  const Structure st = pickStructure(rng);
  const Rgb office_floor = vary(rng, Rgb{88, 98, 120}, 0.1);
  constexpr double kLen = 12.6, kHalf = 1.5, kH = 2.7;  // corridor x ∈ [0, 12.6], y ∈ ±1.5
  constexpr double kRoomX = 20.6, kRoomHalf = 4.5;      // office x ∈ [12.6, 20.6], y ∈ ±4.5
  // Floors, ceiling, walls (each its own background instance).
  addSlab(scene, "floor_corridor", {0, -kHalf, -0.1}, {kLen, kHalf, 0}, st.floor, Texture::tiles);
  addSlab(scene, "floor_office", {kLen, -kRoomHalf, -0.1}, {kRoomX, kRoomHalf, 0}, office_floor,
          Texture::carpet);
  addSlab(scene, "ceiling", {0, -kRoomHalf, kH}, {kRoomX, kRoomHalf, kH + 0.1}, st.ceiling,
          Texture::speckle);
  addWallX(scene, "wall_corridor_south", 0, kLen, -kHalf, -1, kH, st.wall);
  addWallX(scene, "wall_corridor_north", 0, kLen, kHalf, +1, kH, st.wall);
  addWallY(scene, "wall_corridor_end", -kHalf, kHalf, 0, -1, kH, st.wall);
  addWallY(scene, "wall_office_west_south", -kRoomHalf, -kHalf, kLen, -1, kH, st.wall);
  addWallY(scene, "wall_office_west_north", kHalf, kRoomHalf, kLen, -1, kH, st.wall);
  addWallX(scene, "wall_office_south", kLen, kRoomX, -kRoomHalf, -1, kH, st.wall);
  addWallX(scene, "wall_office_north", kLen, kRoomX, kRoomHalf, +1, kH, st.wall);
  addWallY(scene, "wall_office_east", -kRoomHalf, kRoomHalf, kRoomX, +1, kH, st.wall);

  // Corridor: 7 slots per side; every category at least twice in the first metres.
  // Shuffled in groups so that the first five slots of each side (passed within the first
  // 300 frames) hold a door, a file cabinet, a chair and a refrigerator.
  auto groups = [&rng](std::vector<std::vector<Kind>> parts) {
    std::vector<Kind> out;
    for (auto& g : parts) {
      shuffle(g, rng);
      out.insert(out.end(), g.begin(), g.end());
    }
    return out;
  };
  const std::vector<Kind> north = groups({{Kind::door, Kind::cabinet, Kind::fridge},
                                          {Kind::door, Kind::chair},
                                          {Kind::door, Kind::cabinet}});
  const std::vector<Kind> south = groups({{Kind::cabinet, Kind::door, Kind::chair},
                                          {Kind::door, Kind::fridge},
                                          {Kind::box, Kind::door}});
  for (int i = 0; i < 7; ++i) {
    const double x = 3.2 + 1.35 * i + rng.uniform(-0.12, 0.12);
    addAtWall(scene, rng, north[static_cast<std::size_t>(i)], 1, kHalf, x);
    addAtWall(scene, rng, south[static_cast<std::size_t>(i)], 0, -kHalf, x + 0.3);
  }
  for (int i = 0; i < 3; ++i) {  // notices between the slots
    addPaperOnWall(scene, rng, 1, kHalf, 3.2 + 1.35 * (2 * i + 0.5) + rng.uniform(-0.05, 0.05));
    addPaperOnWall(scene, rng, 0, -kHalf, 3.5 + 1.35 * (2 * i + 1.5) + rng.uniform(-0.05, 0.05));
  }
  addAtWall(scene, rng, Kind::door, 2, 0.0, rng.uniform(-0.4, 0.4));  // corridor end door
  // Near the start (seen on the way back): a poster, a bin and a notice.
  addAtWall(scene, rng, Kind::poster, 1, kHalf, 1.5 + rng.uniform(-0.2, 0.2));
  addAtWall(scene, rng, Kind::bin, 0, -kHalf, 1.4 + rng.uniform(-0.2, 0.2));
  addPaperOnWall(scene, rng, 0, -kHalf, 2.3 + rng.uniform(-0.1, 0.1));

  // Office: a meeting table with chairs and papers, cabinets and a fridge on the walls.
  {
    SceneObject table = makeTable(rng, rng.uniform(1.4, 1.8), rng.uniform(0.8, 0.95));
    table.world_from_object =
        pose(16.6 + rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0, rng.uniform(-0.15, 0.15));
    const SceneObject& t = scene.add(std::move(table));
    const SceneObject table_copy = t;
    dressTable(scene, rng, table_copy, 2);
    const Eigen::Vector3d size = table_copy.size();
    for (int s = -1; s <= 1; s += 2) {
      for (int k = 0; k < 2; ++k) {
        if (rng.chance(0.2)) continue;
        SceneObject chair = makeChair(rng);
        const double x = (k - 0.5) * size.x() * 0.5;
        const double y = s * (size.y() / 2 + 0.25);
        chair.world_from_object = table_copy.world_from_object *
                                  pose(x, y, 0, (s > 0 ? kPi : 0) + rng.uniform(-0.4, 0.4));
        scene.add(std::move(chair));
      }
    }
  }
  {
    SceneObject desk = makeTable(rng, rng.uniform(1.2, 1.5), 0.75);
    desk.world_from_object = pose(19.2, -3.2, 0, kPi / 2 + rng.uniform(-0.1, 0.1));
    const SceneObject d = scene.add(std::move(desk));
    dressTable(scene, rng, d, 1);
  }
  std::vector<Kind> office_south = {Kind::cabinet, Kind::cabinet, Kind::chair, Kind::box};
  std::vector<Kind> office_north = {Kind::fridge, Kind::cabinet, Kind::door, Kind::poster};
  shuffle(office_south, rng);
  shuffle(office_north, rng);
  for (int i = 0; i < 4; ++i) {
    addAtWall(scene, rng, office_south[static_cast<std::size_t>(i)], 0, -kRoomHalf,
              13.6 + 1.3 * i + rng.uniform(-0.1, 0.1));
    addAtWall(scene, rng, office_north[static_cast<std::size_t>(i)], 1, kRoomHalf,
              13.8 + 1.4 * i + rng.uniform(-0.1, 0.1));
  }
  addAtWall(scene, rng, Kind::door, 3, kRoomX, rng.uniform(-1.5, 1.5));
  addAtWall(scene, rng, Kind::cabinet, 3, kRoomX, 2.8);
  addPaperOnWall(scene, rng, 3, kRoomX, -2.6);
  addPaperOnWall(scene, rng, 1, kRoomHalf, 14.5);
  addPaperOnWall(scene, rng, 0, -kRoomHalf, 15.55);

  for (double x = 1.5; x < kLen; x += 2.6) addLight(scene, rng, x, 0, kH - 0.1);
  for (double x : {14.6, 18.6}) {
    for (double y : {-2.2, 2.2}) addLight(scene, rng, x, y, kH - 0.1);
  }
  scene.rig.default_path = "robot";
  scene.rig.route = {{0.6, 0.0},  {12.0, 0.0}, {14.2, 0.0}, {14.2, -2.5}, {18.0, -2.3},
                     {19.2, 0.0}, {18.0, 2.5}, {14.2, 2.6}, {14.2, 0.0},  {12.0, 0.0}};
  scene.rig.target = Eigen::Vector3d(16.6, 0, 0.8);
  scene.rig.orbit_radius = 2.6;
  scene.rig.orbit_height = 1.4;
  scene.rig.static_eye = Eigen::Vector3d(0.6, 0, 1.4);
  scene.finalize(scene.name);
  return scene;
}

Scene tabletopStatic(std::uint32_t seed) {
  Rng rng(seed);
  Scene scene;
  scene.name = "tabletop-static";
  scene.seed = seed;
  scene.ambient = rng.uniform(0.3, 0.4);
  const Structure st = pickStructure(rng);
  constexpr double kHalf = 2.5, kH = 2.6;
  addSquareRoom(scene, kHalf, kH, st, Texture::carpet);
  SceneObject table = makeTable(rng, 1.2, 0.8);
  table.world_from_object = pose(0, 0, 0, 0);
  const SceneObject t = scene.add(std::move(table));
  const double top = t.bbox_max.z();
  // Objects of various shapes and colours on the table top (a 3 × 2 grid, jittered).
  static constexpr std::array<Rgb, 8> kColours = {
      Rgb{200, 40, 40},   Rgb{40, 150, 60}, Rgb{40, 70, 190},  Rgb{230, 200, 40},
      Rgb{240, 240, 235}, Rgb{30, 30, 30},  Rgb{200, 120, 40}, Rgb{140, 60, 160}};
  int slot = 0;
  for (int gx = 0; gx < 3; ++gx) {
    for (int gy = 0; gy < 2; ++gy, ++slot) {
      const double x = -0.36 + 0.36 * gx + rng.uniform(-0.05, 0.05);
      const double y = -0.18 + 0.36 * gy + rng.uniform(-0.04, 0.04);
      SceneObject o;
      o.category = kDistractor;
      const Rgb c = vary(rng, rng.pick(kColours), 0.05);
      const int shape = rng.integer(0, 3);
      if (shape == 0) {  // can
        o.name = "can";
        Part p = cylinder("can", {0, 0, 0.06}, 0.066, 0.12, c);
        p.shiny = rng.chance(0.4);
        o.parts.push_back(p);
      } else if (shape == 1) {  // mug with a handle
        o.name = "mug";
        o.parts.push_back(cylinder("mug", {0, 0, 0.05}, 0.085, 0.1, c));
        o.parts.push_back(box("mug_handle", {0.05, 0, 0.05}, {0.02, 0.012, 0.06}, c));
      } else if (shape == 2) {  // book or box
        o.name = "box";
        const Eigen::Vector3d s(rng.uniform(0.1, 0.22), rng.uniform(0.08, 0.18),
                                rng.uniform(0.04, 0.16));
        o.parts.push_back(
            box("box", {0, 0, s.z() / 2}, s, c, rng.chance(0.5) ? Texture::poster : Texture::none));
      } else {  // bottle
        o.name = "bottle";
        o.parts.push_back(cylinder("bottle", {0, 0, 0.1}, 0.07, 0.2, c));
        o.parts.push_back(cylinder("bottle_neck", {0, 0, 0.23}, 0.028, 0.06, c));
      }
      for (Part& p : o.parts) p.dark = luminance(p.rgb) < 40;
      o.world_from_object = pose(x, y, top, rng.uniform(0, 2 * kPi));
      scene.add(std::move(o));
    }
  }
  SceneObject paper = makePaper(rng, false);
  paper.world_from_object =
      pose(rng.uniform(-0.1, 0.1), -0.33, top, kPi / 2 + rng.uniform(-0.3, 0.3));
  scene.add(std::move(paper));
  SceneObject chair = makeChair(rng);
  chair.world_from_object = pose(0.75, 0.0, 0, kPi / 2 + rng.uniform(-0.3, 0.3));
  scene.add(std::move(chair));
  addAtWall(scene, rng, Kind::cabinet, 3, kHalf, -1.2);
  addPaperOnWall(scene, rng, 3, kHalf, 0.4);
  addAtWall(scene, rng, Kind::poster, 3, kHalf, 1.3);
  addLight(scene, rng, 0, -0.6, kH - 0.1);
  addLight(scene, rng, 0.4, 0.9, kH - 0.1);
  scene.rig.default_path = "static";
  scene.rig.target = Eigen::Vector3d(0.05, 0, top);
  scene.rig.static_eye = Eigen::Vector3d(-0.95 + rng.uniform(-0.05, 0.05), rng.uniform(-0.1, 0.1),
                                         top + 0.62 + rng.uniform(-0.04, 0.04));
  scene.rig.orbit_radius = 1.1;
  scene.rig.orbit_height = top + 0.6;
  scene.rig.route = {{-1.3, -0.9}, {-1.3, 0.9}, {1.5, 0.9}, {1.5, -0.9}, {-1.3, -0.9}};
  scene.finalize(scene.name);
  return scene;
}

Scene cabinetOrbit(std::uint32_t seed) {
  Rng rng(seed);
  Scene scene;
  scene.name = "cabinet-orbit";
  scene.seed = seed;
  scene.ambient = rng.uniform(0.3, 0.4);
  const Structure st = pickStructure(rng);
  constexpr double kHalf = 3.5, kH = 2.7;
  addSquareRoom(scene, kHalf, kH, st, Texture::tiles);
  SceneObject cabinet = makeFileCabinet(rng);
  cabinet.world_from_object = pose(0, 0, 0, rng.uniform(0, 2 * kPi));
  const SceneObject c = scene.add(std::move(cabinet));
  addAtWall(scene, rng, Kind::door, 1, kHalf, rng.uniform(-1.5, 1.5));
  addAtWall(scene, rng, Kind::fridge, 2, -kHalf, rng.uniform(-1.5, 1.5));
  addAtWall(scene, rng, Kind::chair, 0, -kHalf, rng.uniform(-1.5, 1.5));
  addPaperOnWall(scene, rng, 3, kHalf, rng.uniform(-1.5, 1.5));
  addAtWall(scene, rng, Kind::poster, 0, -kHalf, 2.2);
  addLight(scene, rng, -1.2, -1.2, kH - 0.1);
  addLight(scene, rng, 1.2, 1.2, kH - 0.1);
  scene.rig.default_path = "orbit";
  scene.rig.target = Eigen::Vector3d(0, 0, 0.5 * c.bbox_max.z());
  scene.rig.orbit_radius = rng.uniform(1.8, 2.2);
  scene.rig.orbit_height = rng.uniform(1.2, 1.5);
  scene.rig.static_eye = Eigen::Vector3d(-2.0, 0, 1.3);
  scene.rig.route = {{-2.2, -2.2}, {2.2, -2.2}, {2.2, 2.2}, {-2.2, 2.2}, {-2.2, -2.2}};
  scene.finalize(scene.name);
  return scene;
}

}  // namespace

std::vector<std::string> presetNames() {
  return {"office-tour", "tabletop-static", "cabinet-orbit"};
}

Scene makeScene(const std::string& preset, std::uint32_t seed) {
  if (preset == "office-tour") return officeTour(seed);
  if (preset == "tabletop-static") return tabletopStatic(seed);
  if (preset == "cabinet-orbit") return cabinetOrbit(seed);
  throw Error("--scene " + preset,
              "unknown scene preset (known: office-tour, tabletop-static, cabinet-orbit, or a "
              "scene .json file)");
}

}  // namespace segcat::synth
