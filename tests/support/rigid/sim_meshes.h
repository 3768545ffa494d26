// Meshes for the simulated-object tests (header-only).
#pragma once

#include <Eigen/Core>

#include "graspose/io/ply.h"

namespace graspose::testing {

// A wedge (a box whose top edge runs along -x) of W x L x H in O, written as PLY in mm.
inline io::Mesh WedgeMesh(double w, double l, double h) {
  io::Mesh mesh;
  mesh.vertices.resize(3, 6);
  mesh.vertices << -w / 2, w / 2, w / 2, -w / 2, -w / 2, -w / 2,  //
      -l / 2, -l / 2, l / 2, l / 2, -l / 2, l / 2,                //
      0, 0, 0, 0, h, h;
  // Outward-facing triangles (counter-clockwise seen from outside): bottom, front (-y), back
  // (+y), slope, left (-x).
  mesh.triangles.resize(3, 8);
  mesh.triangles.col(0) = Eigen::Vector3i(0, 2, 1);
  mesh.triangles.col(1) = Eigen::Vector3i(0, 3, 2);
  mesh.triangles.col(2) = Eigen::Vector3i(0, 1, 4);
  mesh.triangles.col(3) = Eigen::Vector3i(3, 5, 2);
  mesh.triangles.col(4) = Eigen::Vector3i(1, 2, 5);
  mesh.triangles.col(5) = Eigen::Vector3i(1, 5, 4);
  mesh.triangles.col(6) = Eigen::Vector3i(0, 4, 5);
  mesh.triangles.col(7) = Eigen::Vector3i(0, 5, 3);
  return mesh;
}

}  // namespace graspose::testing
