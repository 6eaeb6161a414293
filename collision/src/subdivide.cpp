#include "untangle/collision/subdivide.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include <algorithm>
#include <numeric>

namespace untangle {
namespace {

struct Traits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
};
using Mesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

// One OpenMesh mesh of the welded topology whose points are 3 channels of per-vertex data.
Mesh build(const std::vector<uint32_t>& vertexOf, size_t vertices, const std::vector<uint32_t>& indices,
           const std::function<OpenMesh::Vec3d(size_t)>& point) {
  Mesh mesh;
  std::vector<Mesh::VertexHandle> handles(vertices);
  for (size_t v = 0; v < vertices; ++v) handles[v] = mesh.add_vertex(point(v));
  for (size_t t = 0; t + 2 < indices.size(); t += 3)
    mesh.add_face(handles[vertexOf[indices[t]]], handles[vertexOf[indices[t + 1]]], handles[vertexOf[indices[t + 2]]]);
  return mesh;
}

Mesh subdivide(Mesh mesh, int times) {
  OpenMesh::Subdivider::Uniform::LoopT<Mesh, double> loop;
  loop.attach(mesh);
  loop(static_cast<size_t>(times));
  loop.detach();
  return mesh;
}

}  // namespace

MeshInstance loopSubdivide(const MeshInstance& in, int times) {
  // Weld: compact indices of the first vertex at each position.
  const std::vector<uint32_t> weld = weldByPosition(in.mesh.positions);
  std::vector<uint32_t> compact(weld.size());
  std::vector<uint32_t> representative;
  for (size_t v = 0; v < weld.size(); ++v) {
    if (weld[v] == v) compact[v] = static_cast<uint32_t>(representative.size()), representative.push_back(static_cast<uint32_t>(v));
    else compact[v] = compact[weld[v]];
  }
  const size_t n = representative.size();
  const Mesh geometry = subdivide(build(compact, n, in.mesh.indices, [&](size_t v) {
    const glm::vec3& p = in.mesh.positions[representative[v]];
    return OpenMesh::Vec3d(p.x, p.y, p.z);
  }), times);

  MeshInstance out;
  out.node = in.node;
  out.label = in.label + " (Loop x" + std::to_string(times) + ")";
  out.sourceMesh = in.sourceMesh;
  for (const auto& v : geometry.vertices()) {
    const auto& p = geometry.point(v);
    out.mesh.positions.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
  }
  for (const auto& f : geometry.faces())
    for (const auto& v : geometry.fv_range(f)) out.mesh.indices.push_back(static_cast<uint32_t>(v.idx()));
  if (!in.skinned()) {
    out.triangleLimb.assign(static_cast<size_t>(out.mesh.triangleCount()), in.triangleLimb.empty() ? in.node : in.triangleLimb[0]);
    return out;
  }
  // Dense weights, 3 joints per pass.
  const size_t joints = in.joints.size();
  std::vector<std::vector<double>> dense(out.mesh.positions.size(), std::vector<double>(joints, 0.0));
  for (size_t first = 0; first < joints; first += 3) {
    const Mesh w = subdivide(build(compact, n, in.mesh.indices, [&](size_t v) {
      OpenMesh::Vec3d c(0, 0, 0);
      const uint32_t src = representative[v];
      for (uint32_t i = in.influenceStart[src]; i < in.influenceStart[src + 1]; ++i) {
        const size_t j = in.influenceJoint[i];
        if (j >= first && j < first + 3) c[static_cast<int>(j - first)] += in.influenceWeight[i];
      }
      return c;
    }), times);
    size_t v = 0;
    for (const auto& h : w.vertices()) {
      for (size_t k = 0; k < 3 && first + k < joints; ++k) dense[v][first + k] = w.point(h)[static_cast<int>(k)];
      ++v;
    }
  }
  out.joints = in.joints;
  out.inverseBind = in.inverseBind;
  out.influenceStart.push_back(0);
  for (const auto& wv : dense) {
    std::vector<size_t> order(joints);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return wv[a] > wv[b]; });
    double sum = 0.0;
    const size_t keep = std::min<size_t>(4, joints);
    for (size_t k = 0; k < keep; ++k) sum += std::max(0.0, wv[order[k]]);
    for (size_t k = 0; k < keep; ++k) {
      const double w = std::max(0.0, wv[order[k]]);
      if (w <= 0.0) continue;
      out.influenceJoint.push_back(static_cast<uint16_t>(order[k]));
      out.influenceWeight.push_back(static_cast<float>(w / sum));
    }
    out.influenceStart.push_back(static_cast<uint32_t>(out.influenceJoint.size()));
  }
  assignSkinnedTriangles(out);
  return out;
}

}  // namespace untangle
