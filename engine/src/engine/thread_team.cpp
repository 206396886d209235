#include "dilatancy/parallel/thread_team.hpp"

#include <chrono>
#include <string>

#include "dilatancy/core/error.hpp"

namespace dilatancy::parallel {

namespace {

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Pauses before the first yield: ~10 µs where a pause takes a few cycles, 73 µs on the Zen 5
// VMs here (17.8 ns a pause; a yield, a system call, 1.2 µs).
constexpr unsigned kPausePolls = 4096;

/// One poll's wait: a pause for the first kPausePolls polls, then a yield of the core.
inline void pause_or_yield(unsigned polls) noexcept {
  if (polls < kPausePolls) {
    cpu_relax();
  } else {
    std::this_thread::yield();
  }
}

/// Returns once done(word) holds: spins for up to kSpinSeconds, then sleeps on the word.
/// Every writer of the word calls notify_all after its store, so a sleeper always wakes.
/// The spin yields the core after the first few microseconds: on a machine with more runnable
/// threads than cores, the thread we wait for may be waiting for our core.
template <class Done>
void wait_until(const std::atomic<std::uint32_t>& word, Done done) {
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + std::chrono::duration_cast<clock::duration>(
                                           std::chrono::duration<double>(ThreadTeam::kSpinSeconds));
  for (unsigned polls = 1;; ++polls) {
    if (done(word.load(std::memory_order_acquire))) return;
    pause_or_yield(polls);
    if (polls % 256 == 0 && clock::now() > deadline) break;  // the clock read is ~25 ns
  }
  for (;;) {
    const std::uint32_t seen = word.load(std::memory_order_acquire);
    if (done(seen)) return;
    word.wait(seen, std::memory_order_acquire);
  }
}

constexpr std::uint64_t claim_word(std::uint32_t generation, std::uint64_t chunks, std::uint64_t next) noexcept {
  return (static_cast<std::uint64_t>(generation) << 32) | (chunks << 16) | next;
}

}  // namespace

void ChunkMark::wait(std::uint64_t run) const noexcept {
  for (unsigned polls = 1; !is_set(run); ++polls) pause_or_yield(polls);
}

ThreadTeam::ThreadTeam(std::size_t size) : size_(size) {
  if (size < 1 || size > kMaxSize)
    throw core::ConfigError("thread team of " + std::to_string(size) + " threads: expected 1 to " +
                            std::to_string(kMaxSize));
  workers_.reserve(size - 1);
  try {
    for (std::size_t k = 1; k < size; ++k) workers_.emplace_back([this] { work_loop(); });
  } catch (...) {
    stopping_.store(true);
    generation_.fetch_add(1, std::memory_order_release);
    generation_.notify_all();
    for (auto& w : workers_) w.join();
    throw;
  }
}

ThreadTeam::~ThreadTeam() {
  stopping_.store(true, std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  for (auto& w : workers_) w.join();
}

void ThreadTeam::take_chunks(std::uint32_t generation) noexcept {
  std::uint64_t word = claim_.load(std::memory_order_acquire);
  for (;;) {
    const auto chunks = static_cast<std::uint32_t>((word >> 16) & 0xFFFF);
    const auto next = static_cast<std::uint32_t>(word & 0xFFFF);
    if (static_cast<std::uint32_t>(word >> 32) != generation || next >= chunks) return;
    // Acquire: the job's context is visible to whoever takes one of its chunks.
    if (!claim_.compare_exchange_weak(word, word + 1, std::memory_order_acq_rel, std::memory_order_acquire))
      continue;
    try {
      invoke_(context_, next);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex_);
      if (!error_) error_ = std::current_exception();
    }
    // Release: what the chunk wrote is visible to the caller that sees the count complete.
    if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == chunks) done_.notify_all();
    word = claim_.load(std::memory_order_acquire);
  }
}

void ThreadTeam::dispatch(std::size_t chunks, void* context, Invoke invoke) {
  if (chunks > kMaxSize)
    throw core::ConfigError("thread team: " + std::to_string(chunks) + " chunks in one run: expected at most " +
                            std::to_string(kMaxSize));
  context_ = context;
  invoke_ = invoke;
  done_.store(0, std::memory_order_relaxed);
  const std::uint32_t generation = generation_.load(std::memory_order_relaxed) + 1;
  // Chunk 0 is the caller's before anyone can take it: so a run's chunk c is done by the same
  // thread run after run (when the workers keep up), and the data it writes stays in that
  // core's cache for the next run. Release: the job is visible to a thread that takes a chunk.
  claim_.store(claim_word(generation, chunks, 1), std::memory_order_release);
  generation_.store(generation, std::memory_order_release);
  generation_.notify_all();
  try {
    invoke_(context_, 0);
  } catch (...) {
    const std::lock_guard<std::mutex> lock(error_mutex_);
    if (!error_) error_ = std::current_exception();
  }
  done_.fetch_add(1, std::memory_order_acq_rel);
  take_chunks(generation);
  const auto all = static_cast<std::uint32_t>(chunks);
  wait_until(done_, [all](std::uint32_t finished) { return finished == all; });
  std::exception_ptr error;
  {
    const std::lock_guard<std::mutex> lock(error_mutex_);
    std::swap(error, error_);
  }
  if (error) std::rethrow_exception(error);
}

void ThreadTeam::work_loop() {
  std::uint32_t seen = 0;
  for (;;) {
    wait_until(generation_, [seen](std::uint32_t g) { return g != seen; });
    seen = generation_.load(std::memory_order_acquire);
    if (stopping_.load(std::memory_order_acquire)) return;
    take_chunks(seen);
  }
}

}  // namespace dilatancy::parallel
