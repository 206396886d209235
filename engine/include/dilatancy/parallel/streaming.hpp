#pragma once
/// Handing data to another core: stores that go around this core's cache (x86 non-temporal
/// stores, part of baseline x86-64's SSE2).
///
/// Why: a buffer another thread read last time is in that core's cache, so writing it with
/// ordinary stores first fetches every line back (a read for ownership, one cross-core miss
/// per line: 11 µs for the 64 KB a force range of N = 4000 reads, measured on the 2-core VM of
/// docs/performance.md); streaming stores write the lines to memory without fetching them
/// (2.6 µs), and the reader then streams them in. The values are copied exactly.
#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dilatancy::parallel {

/// out[s] = in[index[s]] for every s; out must be 16-byte aligned (std::vector<double>'s data
/// is). Call streaming_fence() before another thread may read out.
inline void gather_streaming(const std::vector<std::uint32_t>& index, const double* in, double* out) noexcept {
  const std::size_t n = index.size();
  std::size_t s = 0;
#if defined(__SSE2__)
  if (reinterpret_cast<std::uintptr_t>(out) % 16 == 0) {
    for (; s + 1 < n; s += 2) _mm_stream_pd(out + s, _mm_set_pd(in[index[s + 1]], in[index[s]]));
  }
#endif
  for (; s < n; ++s) out[s] = in[index[s]];
}

/// Orders the streaming stores before the stores that follow (the release that publishes the
/// buffer to the reader).
inline void streaming_fence() noexcept {
#if defined(__SSE2__)
  _mm_sfence();
#endif
}

}  // namespace dilatancy::parallel
