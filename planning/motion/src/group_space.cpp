#include "group_space.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/planners/est/BiEST.h>
#include <ompl/geometric/planners/est/EST.h>
#include <ompl/geometric/planners/fmt/BFMT.h>
#include <ompl/geometric/planners/fmt/FMT.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/kpiece/BKPIECE1.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/kpiece/LBKPIECE1.h>
#include <ompl/geometric/planners/pdst/PDST.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/LazyPRMstar.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/LBTRRT.h>
#include <ompl/geometric/planners/rrt/LazyRRT.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/geometric/planners/rrt/TRRT.h>
#include <ompl/geometric/planners/sbl/SBL.h>
#include <ompl/geometric/planners/stride/STRIDE.h>

#include <algorithm>
#include <sstream>

namespace pbd::planning::motion_detail {

namespace ob = ompl::base;
namespace og = ompl::geometric;

const std::map<std::string, Allocator>& allocators() {
  static const std::map<std::string, Allocator> kAllocators = [] {
    std::map<std::string, Allocator> t;
    auto add = [&t]<class P>(const char* name, P*) {
      t[name] = [](const ob::SpaceInformationPtr& si) { return std::make_shared<P>(si); };
    };
    add("RRTConnect", static_cast<og::RRTConnect*>(nullptr));
    add("RRT", static_cast<og::RRT*>(nullptr));
    add("RRTstar", static_cast<og::RRTstar*>(nullptr));
    add("InformedRRTstar", static_cast<og::InformedRRTstar*>(nullptr));
    add("LazyRRT", static_cast<og::LazyRRT*>(nullptr));
    add("TRRT", static_cast<og::TRRT*>(nullptr));
    add("BiTRRT", static_cast<og::BiTRRT*>(nullptr));
    add("LBTRRT", static_cast<og::LBTRRT*>(nullptr));
    add("PRM", static_cast<og::PRM*>(nullptr));
    add("PRMstar", static_cast<og::PRMstar*>(nullptr));
    add("LazyPRM", static_cast<og::LazyPRM*>(nullptr));
    add("LazyPRMstar", static_cast<og::LazyPRMstar*>(nullptr));
    add("KPIECE1", static_cast<og::KPIECE1*>(nullptr));
    add("BKPIECE1", static_cast<og::BKPIECE1*>(nullptr));
    add("LBKPIECE1", static_cast<og::LBKPIECE1*>(nullptr));
    add("EST", static_cast<og::EST*>(nullptr));
    add("BiEST", static_cast<og::BiEST*>(nullptr));
    add("SBL", static_cast<og::SBL*>(nullptr));
    add("STRIDE", static_cast<og::STRIDE*>(nullptr));
    add("PDST", static_cast<og::PDST*>(nullptr));
    add("FMT", static_cast<og::FMT*>(nullptr));
    add("BFMT", static_cast<og::BFMT*>(nullptr));
    add("BITstar", static_cast<og::BITstar*>(nullptr));
    return t;
  }();
  return kAllocators;
}

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

namespace {

// OMPL's motion checks, answered by the request's GroupChecker.
class Validator : public ob::MotionValidator {
 public:
  Validator(const ob::SpaceInformationPtr& si, CheckerSlot c, int n)
      : ob::MotionValidator(si), slot_(std::move(c)), n_(n) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const Eigen::VectorXd a = vec(s1), b = vec(s2);
    const bool ok = (*slot_)->motion(a, b);
    if (ok)
      ++valid_;
    else
      ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last) const override {
    // Only some planners (LazyRRT's relatives) ask where a motion stops;
    // report the last valid point at the check spacing (a motion all of
    // whose points pass is then certified, if the checker certifies).
    GroupChecker* c = *slot_;
    const Eigen::VectorXd a = vec(s1), b = vec(s2);
    const int n = c->segments(a, b);
    for (int k = 1; k <= n; ++k) {
      const Eigen::VectorXd next = a + (b - a) * (static_cast<double>(k) / n);
      if (!c->valid(next)) {
        if (last.first)
          si_->getStateSpace()->interpolate(s1, s2, static_cast<double>(k - 1) / n, last.first);
        last.second = static_cast<double>(k - 1) / n;
        ++invalid_;
        return false;
      }
    }
    if (c->certifies() && !c->certified(a, b)) {
      // Blocked between two checks: the start is the last point known good.
      if (last.first) si_->copyState(last.first, s1);
      last.second = 0;
      ++invalid_;
      return false;
    }
    ++valid_;
    return true;
  }

 private:
  [[nodiscard]] Eigen::VectorXd vec(const ob::State* s) const {
    return Eigen::Map<const Eigen::VectorXd>(s->as<ob::RealVectorStateSpace::StateType>()->values,
                                             n_);
  }
  CheckerSlot slot_;
  Eigen::Index n_;
};

}  // namespace

ob::Planner& GroupSpace::planner_for(const PlannerOptions& o, const Allocator& allocate,
                                     const ob::ProblemDefinitionPtr& pdef) {
  if (!planner || planner_name != o.planner || range != o.range) {
    planner = allocate(si);
    if (o.range > 0 && planner->params().hasParam("range"))
      planner->params().setParam("range", fmt(o.range));
    planner_name = o.planner;
    range = o.range;
  } else {
    planner->clear();
  }
  planner->setProblemDefinition(pdef);
  if (!planner->isSetup()) planner->setup();
  return *planner;
}

GroupSpace make_space(const RobotModel& m, const Group& g) {
  const auto n = static_cast<unsigned>(g.variables.size());
  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (unsigned i = 0; i < n; ++i) {
    bounds.setLow(i, m.lower()[g.variables[i]]);
    bounds.setHigh(i, m.upper()[g.variables[i]]);
  }
  space->setBounds(bounds);
  GroupSpace gs;
  gs.si = std::make_shared<ob::SpaceInformation>(space);
  gs.link_levers = link_lever_arms(m, g.variables);
  for (int v = 0; v < m.variable_count(); ++v)
    if (std::find(g.variables.begin(), g.variables.end(), v) == g.variables.end())
      gs.others.push_back(v);
  gs.si->setStateValidityChecker([slot = gs.slot](const ob::State* s) {
    return (*slot)->valid(s->as<ob::RealVectorStateSpace::StateType>()->values);
  });
  gs.si->setMotionValidator(std::make_shared<Validator>(gs.si, gs.slot, static_cast<int>(n)));
  gs.si->setup();
  return gs;
}

}  // namespace pbd::planning::motion_detail
