#pragma once

// The octomap::OcTree inside a perception::TableMap, for planning's
// collision checking (FCL takes an OcTree). Includes OctoMap: include it only
// where the tree itself is needed.

#include <octomap/OcTree.h>
#include <memory>

#include "pbd/perception/scene/table_map.hpp"

namespace pbd::perception {

struct OctreeAccess {
  /// The map's tree (table frame, m). Valid while the map lives; changes with insert().
  [[nodiscard]] static const octomap::OcTree& tree(const TableMap& map) noexcept;
  /// A copy of the map's tree, owned by the caller.
  [[nodiscard]] static std::unique_ptr<octomap::OcTree> copy(const TableMap& map);
};

}  // namespace pbd::perception
