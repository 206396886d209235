#pragma once
/// A persistent team of threads for the engine's step (integrator.threads, issue 5).
///
/// run(chunks, work) calls work(c) once for every chunk c in [0, chunks) and returns when all
/// have returned. The calling thread and the size() − 1 workers (created once, with the team)
/// take chunks in turn, each the next one not yet taken: so when a worker is late (descheduled
/// on a busy machine) the caller takes its chunks instead of waiting for it. What a chunk
/// computes must therefore depend on c alone, never on who runs it or when; the engine cuts
/// its loops into fixed pieces, one per member, and keeps the order of every sum
/// (granular_system.hpp), so its results are the same bit for bit on any team. Chunk 0 is
/// always the caller's, so with workers that keep up, chunk c runs on the same thread every
/// time and its data stay in that core's cache.
///
/// A step makes a handful of runs of a few microseconds each, so the workers do not go to
/// sleep between them: they spin for up to kSpinSeconds (the gaps inside a step are shorter)
/// and then sleep on a futex (std::atomic::wait), so a team that is not in use costs no CPU.
/// Everything written by work(c) is visible to the caller when run() returns.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace dilatancy::parallel {

/// Chunk c of `chunks` equal blocks of [0, n): [first, second). The element-wise loops of a
/// step (stepper updates, staleness check) cut the grain indices this way when the force
/// evaluation has not cut them yet (grains_of).
[[nodiscard]] constexpr std::pair<std::size_t, std::size_t> block_of(std::size_t n, std::size_t chunks,
                                                                     std::size_t c) noexcept {
  return {n * c / chunks, n * (c + 1) / chunks};
}

/// Chunk c's grains among n: [cut[c], cut[c + 1]) when `cut` holds chunks + 1 bounds from 0 to
/// n (the force evaluation's cut of the grains into its members' blocks, granular_system.hpp),
/// otherwise block_of(n, chunks, c). The element-wise passes of a step (stepper updates,
/// staleness check) follow the force members' blocks this way, so that each thread updates
/// and checks the grains whose forces it sums: their lines stay in its core's cache.
[[nodiscard]] inline std::pair<std::size_t, std::size_t> grains_of(const std::vector<std::uint32_t>* cut,
                                                                   std::size_t n, std::size_t chunks,
                                                                   std::size_t c) noexcept {
  if (cut != nullptr && cut->size() == chunks + 1 && cut->front() == 0 && cut->back() == n)
    return {(*cut)[c], (*cut)[c + 1]};
  return block_of(n, chunks, c);
}

/// A mark that one chunk of a run sets once part of its work is done, and that later chunks of
/// the same run wait for: a chunk may wait only for earlier chunks, which have been taken and so
/// are running or done (ThreadTeam::run), never for a later one. Runs are told apart by a
/// number the caller counts up (never 0), so a mark needs no reset between runs. Each mark
/// sits on a cache line of its own: one thread writes it while another polls.
class alignas(64) ChunkMark {
 public:
  /// Release: what the chunk wrote before is visible to a thread whose wait(run) returns.
  void set(std::uint64_t run) noexcept { run_.store(run, std::memory_order_release); }
  [[nodiscard]] bool is_set(std::uint64_t run) const noexcept {
    return run_.load(std::memory_order_acquire) == run;
  }
  /// Returns once the mark is set for `run`: spins, and yields the core after the first few
  /// microseconds (the chunk waited for may be waiting for this core).
  void wait(std::uint64_t run) const noexcept;

 private:
  std::atomic<std::uint64_t> run_{0};
};

class ThreadTeam {
 public:
  /// The largest team, and the most chunks of one run: integrator.threads is validated
  /// against it.
  static constexpr std::size_t kMaxSize = 64;
  /// How long a waiting thread spins before it sleeps [s].
  static constexpr double kSpinSeconds = 2e-4;

  /// 1 ≤ size ≤ kMaxSize (core::ConfigError otherwise); starts size − 1 workers.
  explicit ThreadTeam(std::size_t size);
  ~ThreadTeam();
  ThreadTeam(const ThreadTeam&) = delete;  // workers refer to *this
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  [[nodiscard]] std::size_t size() const noexcept { return size_; }

  /// work(c) for every c in [0, chunks), chunks ≤ kMaxSize; returns when all have finished.
  /// An exception thrown by a chunk is rethrown here after all have finished (the first one
  /// caught, if several throw).
  template <class Work>
  void run(std::size_t chunks, Work&& work) {
    if (size_ == 1 || chunks <= 1) {
      for (std::size_t c = 0; c < chunks; ++c) work(c);
      return;
    }
    using W = std::remove_reference_t<Work>;
    dispatch(chunks, const_cast<void*>(static_cast<const void*>(&work)),
             [](void* context, std::size_t chunk) { (*static_cast<W*>(context))(chunk); });
  }

 private:
  using Invoke = void (*)(void*, std::size_t);
  void dispatch(std::size_t chunks, void* context, Invoke invoke);
  /// Runs chunks of job `generation` until none is left untaken.
  void take_chunks(std::uint32_t generation) noexcept;
  void work_loop();

  std::size_t size_;
  // The current job. Written by the caller only while no chunk is taken or running, read by a
  // thread only after it has taken a chunk of that job (claim_ orders the two).
  void* context_ = nullptr;
  Invoke invoke_ = nullptr;
  std::mutex error_mutex_;
  std::exception_ptr error_;
  // Each counter on its own cache line: the threads poll them.
  /// [generation:32 | chunks:16 | next chunk:16]: taking chunk k is one compare-and-swap of
  /// next from k to k + 1 under the same generation, so a late thread cannot take a chunk of a
  /// job that is over.
  alignas(64) std::atomic<std::uint64_t> claim_{0};
  alignas(64) std::atomic<std::uint32_t> done_{0};        // chunks of the current job finished
  alignas(64) std::atomic<std::uint32_t> generation_{0};  // one more per job; workers wait on it
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> workers_;
};

}  // namespace dilatancy::parallel
