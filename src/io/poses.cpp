// Camera poses: TUM trajectory lines, 4x4 matrix files, and interpolation at frame times.
#include "io/detail.hpp"

#include <algorithm>
#include <cmath>

namespace segcat::io {

StampedPose parseTumPose(const TableRow& row, const fs::path& file) {
  if (row.fields.size() < 8) {
    throw Error(file.string(), "line " + std::to_string(row.line) +
                                   ": expected 'timestamp tx ty tz qx qy qz qw', got " +
                                   std::to_string(row.fields.size()) + " fields");
  }
  double v[8];
  for (int i = 0; i < 8; ++i)
    v[i] = parseNumber(row.fields[static_cast<std::size_t>(i)], file, row.line);
  Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // Eigen order: w, x, y, z
  const double norm = q.norm();
  if (!std::isfinite(norm) || norm < 1e-9) {
    throw Error(file.string(), "line " + std::to_string(row.line) + ": invalid quaternion");
  }
  if (!std::isfinite(v[0])) {
    throw Error(file.string(), "line " + std::to_string(row.line) + ": timestamp is not finite");
  }
  if (!isPlausiblePosition(Eigen::Vector3d(v[1], v[2], v[3]))) {
    throw Error(file.string(),
                "line " + std::to_string(row.line) + ": position is not finite or beyond 1e6 m");
  }
  q.normalize();
  StampedPose pose;
  pose.timestamp = v[0];
  pose.world_from_camera = Eigen::Isometry3d::Identity();
  pose.world_from_camera.linear() = q.toRotationMatrix();
  pose.world_from_camera.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
  return pose;
}

std::vector<StampedPose> readTumTrajectory(const fs::path& file) {
  std::vector<StampedPose> poses;
  for (const TableRow& row : readTable(file)) poses.push_back(parseTumPose(row, file));
  if (poses.empty()) throw Error(file.string(), "no poses (empty trajectory file)");
  return poses;
}

std::optional<Eigen::Isometry3d> readPoseMatrix(const fs::path& file) {
  const std::vector<double> v = readNumbers(file);
  if (v.size() != 16) {
    throw Error(file.string(),
                "expected a 4x4 matrix (16 numbers), got " + std::to_string(v.size()) + " numbers");
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(4 * r + c)];
  }
  if (!m.allFinite()) return std::nullopt;
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-2 ||
      m.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
    throw Error(file.string(),
                "not a rigid transform (rotation not orthonormal or last row "
                "not 0 0 0 1)");
  }
  if (!isPlausiblePosition(m.topRightCorner<3, 1>())) {
    throw Error(file.string(), "position is beyond 1e6 m");
  }
  // The file's rotation is orthonormal only to about its printed digits (7-Scenes: 1-2e-4); the
  // pose keeps the rotation of its unit quaternion, so Isometry3d's inverse (the transpose) is
  // exact and the pose is the one a quaternion-based format (TUM trajectory, ROS PoseStamped)
  // stores.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(r).normalized().toRotationMatrix();
  pose.translation() = m.topRightCorner<3, 1>();
  return pose;
}

std::optional<Eigen::Isometry3d> poseAt(const std::vector<StampedPose>& trajectory, double t,
                                        const PoseLookupParams& params) {
  if (trajectory.empty()) return std::nullopt;
  const auto after =
      std::lower_bound(trajectory.begin(), trajectory.end(), t,
                       [](const StampedPose& p, double time) { return p.timestamp < time; });
  if (after != trajectory.end() && after->timestamp == t) return after->world_from_camera;
  if (after != trajectory.begin() && after != trajectory.end()) {
    const StampedPose& a = *(after - 1);
    const StampedPose& b = *after;
    if (b.timestamp - a.timestamp <= params.max_interpolation_gap) {
      const double s = (t - a.timestamp) / (b.timestamp - a.timestamp);
      const Eigen::Quaterniond qa(a.world_from_camera.rotation());
      const Eigen::Quaterniond qb(b.world_from_camera.rotation());
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = qa.slerp(s, qb).toRotationMatrix();
      pose.translation() =
          (1.0 - s) * a.world_from_camera.translation() + s * b.world_from_camera.translation();
      return pose;
    }
  }
  // Outside the trajectory, or inside a gap too long to interpolate: the nearest sample if close.
  const StampedPose* nearest = nullptr;
  double distance = params.max_nearest_distance;
  if (after != trajectory.end() && after->timestamp - t <= distance) {
    nearest = &*after;
    distance = after->timestamp - t;
  }
  if (after != trajectory.begin() && t - (after - 1)->timestamp <= distance)
    nearest = &*(after - 1);
  if (nearest == nullptr) return std::nullopt;
  return nearest->world_from_camera;
}

}  // namespace segcat::io
