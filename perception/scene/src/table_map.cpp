#include "pbd/perception/scene/table_map.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>

#include "pbd/perception/error/error.hpp"
#include "pbd/perception/scene/octree_access.hpp"

namespace pbd::perception {

namespace {

using Key3 = Eigen::Vector3i;  // OctoMap key as ints (0 .. 65535)
constexpr int kKeyOffset = 32768;
constexpr std::uint8_t kNone = 0, kFree = 1, kOccupied = 2;
constexpr std::uint8_t kFarEnd = 3;  // while tracing only: the end voxel of a far (free-only) ray

// Free and occupied voxels of one frame on a dense grid over the frame's
// bounding box, with per-level counts (levels 1..kLevels, cube edge 2^level)
// so that the merge knows at once whether a cube has updates and whether they
// are all of one kind.
struct UpdateGrid {
  static constexpr int kLevels = 5;  // top blocks of 32^3 voxels
  static constexpr int kTop = 1 << kLevels;
  Key3 origin = Key3::Zero();  // key of cell 0, a multiple of kTop
  Key3 dims = Key3::Zero();    // multiples of kTop
  std::vector<std::uint8_t> code;
  std::array<std::vector<std::uint32_t>, kLevels + 1> free_count, occ_count;  // [0] unused
  std::vector<Key3> endpoints;                    // unique endpoint keys of this frame
  std::vector<octomap::point3d> endpoint_points;  // the first point seen in each

  [[nodiscard]] std::size_t index(const Key3& k) const {
    const Key3 d = k - origin;
    return static_cast<std::size_t>(d.x()) +
           static_cast<std::size_t>(dims.x()) *
               (static_cast<std::size_t>(d.y()) +
                static_cast<std::size_t>(dims.y()) * static_cast<std::size_t>(d.z()));
  }
  [[nodiscard]] bool inside(const Key3& k) const {
    const Key3 d = k - origin;
    return (d.array() >= 0).all() && (d.array() < dims.array()).all();
  }
  void reset(const Key3& lo, const Key3& hi) {
    origin = Key3(lo.x() & ~(kTop - 1), lo.y() & ~(kTop - 1), lo.z() & ~(kTop - 1));
    const Key3 end((hi.x() | (kTop - 1)) + 1, (hi.y() | (kTop - 1)) + 1, (hi.z() | (kTop - 1)) + 1);
    dims = end - origin;
    code.assign(static_cast<std::size_t>(dims.prod()), kNone);
    endpoints.clear();
    endpoint_points.clear();
  }
  [[nodiscard]] std::size_t level_index(int level, const Key3& k) const {
    const Key3 d = (k - origin) / (1 << level);
    const Key3 n = dims / (1 << level);
    return static_cast<std::size_t>(d.x()) +
           static_cast<std::size_t>(n.x()) *
               (static_cast<std::size_t>(d.y()) +
                static_cast<std::size_t>(n.y()) * static_cast<std::size_t>(d.z()));
  }
  void build_counts() {
    for (int l = 1; l <= kLevels; ++l) {
      const Key3 n = dims / (1 << l);
      const Key3 nb = dims / (1 << (l - 1));
      const auto cells = static_cast<std::size_t>(n.prod());
      free_count[static_cast<std::size_t>(l)].assign(cells, 0);
      occ_count[static_cast<std::size_t>(l)].assign(cells, 0);
      auto& fc = free_count[static_cast<std::size_t>(l)];
      auto& oc = occ_count[static_cast<std::size_t>(l)];
      for (int z = 0; z < nb.z(); ++z) {
        for (int y = 0; y < nb.y(); ++y) {
          const std::size_t row_out =
              static_cast<std::size_t>(n.x()) *
              (static_cast<std::size_t>(y / 2) +
               static_cast<std::size_t>(n.y()) * static_cast<std::size_t>(z / 2));
          const std::size_t row_in =
              static_cast<std::size_t>(nb.x()) *
              (static_cast<std::size_t>(y) +
               static_cast<std::size_t>(nb.y()) * static_cast<std::size_t>(z));
          if (l == 1) {
            const std::uint8_t* c = &code[row_in];
            for (int x = 0; x < nb.x(); ++x) {
              fc[row_out + static_cast<std::size_t>(x / 2)] += c[x] == kFree ? 1U : 0U;
              oc[row_out + static_cast<std::size_t>(x / 2)] += c[x] == kOccupied ? 1U : 0U;
            }
          } else {
            const std::uint32_t* f = &free_count[static_cast<std::size_t>(l - 1)][row_in];
            const std::uint32_t* o = &occ_count[static_cast<std::size_t>(l - 1)][row_in];
            for (int x = 0; x < nb.x(); ++x) {
              fc[row_out + static_cast<std::size_t>(x / 2)] += f[x];
              oc[row_out + static_cast<std::size_t>(x / 2)] += o[x];
            }
          }
        }
      }
    }
  }
  // Free and occupied counts of the cube of edge 2^level at `base` (any level).
  [[nodiscard]] std::pair<std::uint64_t, std::uint64_t> counts(int level, const Key3& base) const {
    if (level == 0) {
      if (!inside(base)) return {0, 0};
      const std::uint8_t c = code[index(base)];
      return {c == kFree ? 1 : 0, c == kOccupied ? 1 : 0};
    }
    if (level <= kLevels) {
      if (!inside(base)) return {0, 0};
      const std::size_t i = level_index(level, base);
      return {free_count[static_cast<std::size_t>(level)][i],
              occ_count[static_cast<std::size_t>(level)][i]};
    }
    // A cube bigger than a top block: add up the top blocks inside it.
    const int edge = 1 << level;
    const Key3 lo = base.cwiseMax(origin),
               hi = (base + Key3::Constant(edge)).cwiseMin(origin + dims);
    if ((hi.array() <= lo.array()).any()) return {0, 0};
    std::uint64_t f = 0, o = 0;
    for (int z = lo.z(); z < hi.z(); z += kTop) {
      for (int y = lo.y(); y < hi.y(); y += kTop) {
        for (int x = lo.x(); x < hi.x(); x += kTop) {
          const std::size_t i = level_index(kLevels, Key3(x, y, z));
          f += free_count[kLevels][i];
          o += occ_count[kLevels][i];
        }
      }
    }
    return {f, o};
  }
};

// OcTree with a block merge of an UpdateGrid (needs the protected root).
class MergeTree : public octomap::OcTree {
 public:
  explicit MergeTree(double res) : octomap::OcTree(res) {}
  explicit MergeTree(const octomap::OcTree& t) : octomap::OcTree(t) {}

  // Applies every update of `g` as insertPointCloud's updateNode calls
  // (non-lazy) would: the same leaf values, pruned the same way.
  void merge(const UpdateGrid& g) {
    bool created = false;
    if (this->root == nullptr) {
      this->root = new octomap::OcTreeNode();
      ++this->tree_size;
      created = true;
    }
    visit(this->root, 0, Key3::Zero(), created, g);
    this->size_changed = true;
  }

 private:
  void visit(octomap::OcTreeNode* node, int depth, const Key3& base, bool just_created,
             const UpdateGrid& g) {
    const int level = static_cast<int>(this->tree_depth) - depth;
    const float hit = this->prob_hit_log, miss = this->prob_miss_log;
    if (level == 0) {
      this->updateNodeLogOdds(node, g.code[g.index(base)] == kOccupied ? hit : miss);
      return;
    }
    const auto [nf, no] = g.counts(level, base);
    const bool leaf = !this->nodeHasChildren(node);
    if (leaf && level <= UpdateGrid::kLevels) {
      const std::uint64_t volume = 1ULL << (3 * level);
      // The whole cube gets one kind of update: octomap would expand this
      // leaf (or build it voxel by voxel if new), update every voxel alike
      // and prune it back to one node with the updated value.
      if (nf == volume || no == volume) {
        this->updateNodeLogOdds(node, nf == volume ? miss : hit);
        return;
      }
    }
    // A known leaf already clamped in the direction of all its updates does not change.
    if (leaf && !just_created &&
        ((no == 0 && node->getLogOdds() <= this->clamping_thres_min) ||
         (nf == 0 && node->getLogOdds() >= this->clamping_thres_max))) {
      return;
    }
    const int half = 1 << (level - 1);
    for (unsigned i = 0; i < 8; ++i) {
      const Key3 child_base =
          base + Key3((i & 1U) ? half : 0, (i & 2U) ? half : 0, (i & 4U) ? half : 0);
      const auto [cf, co] = g.counts(level - 1, child_base);
      if (cf + co == 0) continue;
      bool child_new = false;
      if (!this->nodeChildExists(node, i)) {
        if (!this->nodeHasChildren(node) && !just_created) {
          this->expandNode(node);  // a pruned node: 8 children with its value
        } else {
          this->createNodeChild(node, i);
          child_new = true;
        }
      }
      visit(this->getNodeChild(node, i), depth + 1, child_base, child_new, g);
    }
    if (!this->pruneNode(node)) node->updateOccupancyChildren();
  }
};

Key3 key3(const octomap::OcTreeKey& k) { return {k[0], k[1], k[2]}; }
octomap::OcTreeKey okey(const Key3& k) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(k.x()),
                            static_cast<octomap::key_type>(k.y()),
                            static_cast<octomap::key_type>(k.z()));
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void check_options(const TableMapOptions& o) {
  if (!(o.resolution_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "resolution_m", std::to_string(o.resolution_m),
                          "must be positive");
  if (!(o.clamp_min > 0 && o.clamp_min < o.prob_miss && o.prob_miss < 0.5 && 0.5 < o.prob_hit &&
        o.prob_hit < o.clamp_max && o.clamp_max < 1)) {
    throw PerceptionError(ErrorCode::kBadOption, "prob_hit", std::to_string(o.prob_hit),
                          "need 0 < clamp_min < prob_miss < 0.5 < prob_hit < clamp_max < 1");
  }
}

}  // namespace

struct TableMap::Impl {
  TableMapOptions opt;
  std::unique_ptr<MergeTree> tree;
  UpdateGrid grid;
  octomap::KeyRay ray;

  void configure(MergeTree& t) const {
    t.setProbHit(opt.prob_hit);
    t.setProbMiss(opt.prob_miss);
    t.setClampingThresMin(opt.clamp_min);
    t.setClampingThresMax(opt.clamp_max);
  }
};

TableMap::TableMap(TableMapOptions options) : impl_(std::make_unique<Impl>()) {
  check_options(options);
  impl_->opt = options;
  impl_->tree = std::make_unique<MergeTree>(options.resolution_m);
  impl_->configure(*impl_->tree);
}

TableMap::~TableMap() = default;
TableMap::TableMap(TableMap&&) noexcept = default;
TableMap& TableMap::operator=(TableMap&&) noexcept = default;

void TableMap::insert(const PointCloud& cloud) {
  if (cloud.valid_count() == 0)
    throw PerceptionError(ErrorCode::kEmptyCloud, "cloud", "0 points", "no valid point to insert");
  insert(cloud.valid_points(), cloud.sensor_origin(), cloud.far_points());
}

void TableMap::insert(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& origin,
                      const std::vector<Eigen::Vector3f>& free_ends) {
  if (points.empty())
    throw PerceptionError(ErrorCode::kEmptyCloud, "points", "0 points", "no point to insert");
  auto& m = *impl_;
  MergeTree& t = *m.tree;
  const octomap::point3d o(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                           static_cast<float>(origin.z()));
  octomap::OcTreeKey ko;
  if (!t.coordToKeyChecked(o, ko))
    throw PerceptionError(ErrorCode::kBadOption, "origin", "", "outside the map's key range");
  const double max_range = m.opt.max_range_m;
  // Endpoints (or the ends of cut rays) and their bounding box with the origin.
  Key3 lo = key3(ko), hi = key3(ko);
  struct End {
    octomap::point3d p;
    bool hit;
  };
  thread_local std::vector<End> ends;
  ends.clear();
  ends.reserve(points.size() + free_ends.size());
  for (std::size_t i = 0; i < points.size() + free_ends.size(); ++i) {
    const Eigen::Vector3f& q = i < points.size() ? points[i] : free_ends[i - points.size()];
    octomap::point3d p(q.x(), q.y(), q.z());
    bool hit = i < points.size();
    if (max_range >= 0 && (p - o).norm() > max_range) {
      p = o + (p - o).normalized() * static_cast<float>(max_range);
      hit = false;
    }
    octomap::OcTreeKey k;
    if (!t.coordToKeyChecked(p, k)) continue;
    const Key3 kk = key3(k);
    lo = lo.cwiseMin(kk);
    hi = hi.cwiseMax(kk);
    ends.push_back({p, hit});
  }
  // A frame spread over a huge box (points metres away at a fine resolution)
  // would need a huge grid: let OctoMap do it.
  const Eigen::Vector3d extent = (hi - lo).cast<double>() + Eigen::Vector3d::Constant(64);
  if (extent.prod() > 256e6) {
    insert_reference(points,
                     origin);  // (free_ends are dropped: a frame this spread is not a table frame)
    return;
  }
  UpdateGrid& g = m.grid;
  g.reset(lo, hi);
  // Occupied endpoints first (occupied wins over free, as in insertPointCloud).
  for (const auto& e : ends) {
    if (!e.hit) continue;
    const Key3 k = key3(t.coordToKey(e.p));
    std::uint8_t& c = g.code[g.index(k)];
    if (c != kOccupied) {
      c = kOccupied;
      g.endpoints.push_back(k);
      g.endpoint_points.push_back(e.p);
    }
  }
  const auto trace = [&](const octomap::point3d& end) {
    if (!t.computeRayKeys(o, end, m.ray)) return;
    for (const auto& k : m.ray) {
      std::uint8_t& c = g.code[g.index(key3(k))];
      if (c == kNone || c == kFarEnd) c = kFree;
    }
  };
  if (m.opt.discretize) {
    // One ray per endpoint voxel, to the first point that fell in it (closer
    // to the rays of all its points than the voxel centre OctoMap uses).
    for (const auto& p : g.endpoint_points) trace(p);
    // Far rays: one per end voxel too.
    std::vector<std::size_t> marked;
    for (const auto& e : ends) {
      if (e.hit) continue;
      const std::size_t i = g.index(key3(t.coordToKey(e.p)));
      if (g.code[i] != kNone)
        continue;  // an endpoint, or a far end already traced (or crossed: then free already)
      g.code[i] = kFarEnd;
      marked.push_back(i);
      trace(e.p);
    }
    for (const std::size_t i : marked) {
      if (g.code[i] == kFarEnd) g.code[i] = kNone;
    }
  } else {
    for (const auto& e : ends) trace(e.p);
  }
  g.build_counts();
  t.merge(g);
}

void TableMap::insert_reference(const std::vector<Eigen::Vector3f>& points,
                                const Eigen::Vector3d& origin) {
  if (points.empty())
    throw PerceptionError(ErrorCode::kEmptyCloud, "points", "0 points", "no point to insert");
  octomap::Pointcloud pc;
  pc.reserve(points.size());
  for (const auto& q : points) pc.push_back(q.x(), q.y(), q.z());
  impl_->tree->insertPointCloud(
      pc,
      octomap::point3d(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                       static_cast<float>(origin.z())),
      impl_->opt.max_range_m, false, false);
}

Occupancy TableMap::occupancy(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* n = impl_->tree->search(p.x(), p.y(), p.z());
  if (n == nullptr) return Occupancy::kUnknown;
  return impl_->tree->isNodeOccupied(n) ? Occupancy::kOccupied : Occupancy::kFree;
}

double TableMap::probability(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* n = impl_->tree->search(p.x(), p.y(), p.z());
  return n == nullptr ? 0.5 : n->getOccupancy();
}

bool TableMap::any_occupied(const Eigen::AlignedBox3d& box, bool unknown_is_occupied) const {
  if (box.isEmpty()) return false;
  const MergeTree& t = *impl_->tree;
  const octomap::point3d lo(static_cast<float>(box.min().x()), static_cast<float>(box.min().y()),
                            static_cast<float>(box.min().z()));
  const octomap::point3d hi(static_cast<float>(box.max().x()), static_cast<float>(box.max().y()),
                            static_cast<float>(box.max().z()));
  if (unknown_is_occupied) {
    // Every voxel of the box must be known and free.
    octomap::OcTreeKey kl, kh;
    if (!t.coordToKeyChecked(lo, kl) || !t.coordToKeyChecked(hi, kh)) return true;
    for (unsigned z = kl[2]; z <= kh[2]; ++z) {
      for (unsigned y = kl[1]; y <= kh[1]; ++y) {
        for (unsigned x = kl[0]; x <= kh[0]; ++x) {
          const octomap::OcTreeNode* n =
              t.search(okey(Key3(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z))));
          if (n == nullptr || t.isNodeOccupied(n)) return true;
        }
      }
    }
    return false;
  }
  // OctoMap's bbx iterator also returns leaves that only touch the box's
  // faces (and big pruned leaves around it): keep those whose cube overlaps.
  for (auto it = t.begin_leafs_bbx(lo, hi), end = t.end_leafs_bbx(); it != end; ++it) {
    if (!t.isNodeOccupied(*it)) continue;
    const octomap::point3d c = it.getCoordinate();
    const double half = it.getSize() / 2;
    const Eigen::AlignedBox3d cube(Eigen::Vector3d(c.x() - half, c.y() - half, c.z() - half),
                                   Eigen::Vector3d(c.x() + half, c.y() + half, c.z() + half));
    if (!cube.intersection(box).isEmpty() && (cube.intersection(box).sizes().array() > 1e-9).all())
      return true;
  }
  return false;
}

namespace {

template <class F>
void for_each_occupied_voxel(const MergeTree& t, F&& f) {
  for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it) {
    if (!t.isNodeOccupied(*it)) continue;
    const octomap::OcTreeKey k = it.getIndexKey();  // smallest key of the node's cube
    const int edge = 1 << (t.getTreeDepth() - it.getDepth());
    for (int z = 0; z < edge; ++z) {
      for (int y = 0; y < edge; ++y) {
        for (int x = 0; x < edge; ++x) f(Key3(k[0] + x, k[1] + y, k[2] + z));
      }
    }
  }
}

}  // namespace

std::vector<Eigen::Vector3d> TableMap::occupied_centres(const Eigen::AlignedBox3d& box) const {
  std::vector<Eigen::Vector3d> out;
  const MergeTree& t = *impl_->tree;
  for_each_occupied_voxel(t, [&](const Key3& k) {
    const octomap::point3d c = t.keyToCoord(okey(k));
    const Eigen::Vector3d p(c.x(), c.y(), c.z());
    if (box.isEmpty() || box.contains(p)) out.push_back(p);
  });
  return out;
}

std::vector<Eigen::Vector3i> TableMap::occupied_voxels() const {
  std::vector<Eigen::Vector3i> out;
  for_each_occupied_voxel(*impl_->tree,
                          [&](const Key3& k) { out.push_back(k - Key3::Constant(kKeyOffset)); });
  return out;
}

std::size_t TableMap::occupied_count() const {
  std::size_t n = 0;
  for_each_occupied_voxel(*impl_->tree, [&](const Key3&) { ++n; });
  return n;
}

Eigen::Vector3i TableMap::voxel_of(const Eigen::Vector3d& p) const {
  const octomap::OcTreeKey k = impl_->tree->coordToKey(p.x(), p.y(), p.z());
  return key3(k) - Key3::Constant(kKeyOffset);
}

void TableMap::clear_box(const Eigen::AlignedBox3d& box) {
  if (box.isEmpty()) return;
  MergeTree& t = *impl_->tree;
  octomap::OcTreeKey kl, kh;
  if (!t.coordToKeyChecked(box.min().x(), box.min().y(), box.min().z(), kl) ||
      !t.coordToKeyChecked(box.max().x(), box.max().y(), box.max().z(), kh)) {
    throw PerceptionError(ErrorCode::kBadOption, "box", "", "outside the map's key range");
  }
  const float lowest = t.getClampingThresMinLog();
  for (unsigned z = kl[2]; z <= kh[2]; ++z) {
    for (unsigned y = kl[1]; y <= kh[1]; ++y) {
      for (unsigned x = kl[0]; x <= kh[0]; ++x) {
        (void)t.setNodeValue(
            okey(Key3(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z))), lowest);
      }
    }
  }
}

void TableMap::reset() { impl_->tree->clear(); }

void TableMap::save(const std::string& path) const {
  bool ok = false;
  if (ends_with(path, ".bt")) {
    ok = impl_->tree->writeBinaryConst(path);
  } else if (ends_with(path, ".ot")) {
    ok = impl_->tree->write(path);
  } else {
    throw PerceptionError(ErrorCode::kBadOption, "path", path,
                          "must end in .bt (binary) or .ot (full)");
  }
  if (!ok) throw PerceptionError(ErrorCode::kIo, "path", path, "cannot write the octomap");
}

TableMap TableMap::load(const std::string& path, TableMapOptions options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw PerceptionError(ErrorCode::kIo, "path", path, "cannot read the octomap");
  std::unique_ptr<octomap::OcTree> read;
  if (ends_with(path, ".bt")) {
    read = std::make_unique<octomap::OcTree>(options.resolution_m);
    if (!read->readBinary(in))
      throw PerceptionError(ErrorCode::kIo, "path", path, "not an OctoMap binary file");
  } else if (ends_with(path, ".ot")) {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
    auto* tree = dynamic_cast<octomap::OcTree*>(any.get());
    if (tree == nullptr)
      throw PerceptionError(ErrorCode::kIo, "path", path, "not an OctoMap OcTree file");
    read.reset(tree);
    (void)any.release();
  } else {
    throw PerceptionError(ErrorCode::kBadOption, "path", path,
                          "must end in .bt (binary) or .ot (full)");
  }
  options.resolution_m = read->getResolution();
  TableMap map(options);
  map.impl_->tree = std::make_unique<MergeTree>(*read);
  map.impl_->configure(*map.impl_->tree);
  return map;
}

void TableMap::write_binary(std::ostream& out) const { (void)impl_->tree->writeBinaryConst(out); }

double TableMap::resolution() const noexcept { return impl_->tree->getResolution(); }
std::size_t TableMap::node_count() const noexcept { return impl_->tree->size(); }
const TableMapOptions& TableMap::options() const noexcept { return impl_->opt; }

const octomap::OcTree& OctreeAccess::tree(const TableMap& map) noexcept { return *map.impl_->tree; }
std::unique_ptr<octomap::OcTree> OctreeAccess::copy(const TableMap& map) {
  return std::make_unique<octomap::OcTree>(static_cast<const octomap::OcTree&>(*map.impl_->tree));
}

}  // namespace pbd::perception
