#pragma once
/// An odeint algebra (the element-wise loops a stepper runs over its state) that can cut its
/// loops across a ThreadTeam: for_eachN(s1, …, op) calls op(s1[k], …) once for every k, cut
/// into one contiguous chunk of k per team member. Each element's result depends on that element only,
/// so the bits are those of one loop however the range is cut. Without a team (the default)
/// it is odeint's range_algebra: one loop, in order.
///
/// States are random-access containers with size() (state::Coords); the team is set by the
/// owner of the stepper (Simulation::set_threads) through stepper.algebra().team.
#include <cstddef>

#include "dilatancy/parallel/thread_team.hpp"

namespace dilatancy::parallel {

struct TeamAlgebra {
  ThreadTeam* team = nullptr;  // not owned; nullptr or a team of 1: the calling thread

  template <class S1, class Op>
  void for_each1(S1& s1, Op op) const {
    cut(s1.size(), [&](std::size_t begin, std::size_t end) { loop(op, begin, end, s1.data()); });
  }
  template <class S1, class S2, class Op>
  void for_each2(S1& s1, S2& s2, Op op) const {
    cut(s1.size(), [&](std::size_t begin, std::size_t end) { loop(op, begin, end, s1.data(), s2.data()); });
  }
  template <class S1, class S2, class S3, class Op>
  void for_each3(S1& s1, S2& s2, S3& s3, Op op) const {
    cut(s1.size(),
        [&](std::size_t begin, std::size_t end) { loop(op, begin, end, s1.data(), s2.data(), s3.data()); });
  }

 private:
  /// The loop itself, with the operation and the pointers as values (as odeint's own
  /// detail::for_eachN take them): then a store through s1 cannot alias the operation's
  /// coefficients, and the loop vectorises as range_algebra's does.
  template <class Op, class... T>
  static void loop(Op op, std::size_t begin, std::size_t end, T*... s) {
    for (std::size_t k = begin; k < end; ++k) op(s[k]...);
  }

  template <class Range>
  void cut(std::size_t count, const Range& range) const {
    if (team == nullptr || team->size() == 1) {
      range(0, count);
      return;
    }
    const std::size_t chunks = team->size();
    team->run(chunks, [&](std::size_t chunk) {
      const auto [begin, end] = ThreadTeam::chunk(count, chunk, chunks);
      range(begin, end);
    });
  }
};

}  // namespace dilatancy::parallel
