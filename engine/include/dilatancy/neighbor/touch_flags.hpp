#pragma once
/// The touching flags of a block of listed pairs, walked as bits: the second pass of the force
/// loop (GranularSystem::for_each_grain_contact) and of the elastic energy (observe/energy.hpp).
///
/// A first pass over the listed pairs writes flags[c] = 0 or 1 for each pair c of the block
/// (about half the pairs touch, at random: a branch on it is mispredicted half the time, and a
/// store whose address advanced with it waits on it); the second pass visits the set flags in
/// increasing c, 64 at a time from one word of bits. The visits are in list order, so a sum
/// made in them is the sum the loop with a `continue` made, bit for bit.
#include <bit>
#include <cstddef>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dilatancy::neighbor {

/// Flags per word of bits.
inline constexpr std::size_t kFlagWord = 64;

/// Bit b of the result is set when flags[b] (0 or 1) is, for the 64 flags from `flags`.
[[nodiscard]] inline std::uint64_t flag_bits(const std::uint8_t* flags) noexcept {
  std::uint64_t bits = 0;
#if defined(__SSE2__)
  for (int q = 0; q < 4; ++q) {
    const __m128i f = _mm_loadu_si128(reinterpret_cast<const __m128i*>(flags + 16 * q));
    const auto set = static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_slli_epi16(f, 7)));
    bits |= static_cast<std::uint64_t>(set) << (16 * q);
  }
#else
  for (int b = 0; b < 64; ++b) bits |= static_cast<std::uint64_t>(flags[b]) << b;
#endif
  return bits;
}

/// Zeroes flags [count, count rounded up to kFlagWord): the last word's bits then hold no flag
/// past count. `flags` must have room for that many.
inline void clear_flag_tail(std::uint8_t* flags, std::size_t count) noexcept {
  for (std::size_t c = count; c % kFlagWord != 0; ++c) flags[c] = 0;
}

/// visit(c) for every c in [0, count) with flags[c] set, in increasing c. The flags past count
/// up to the next multiple of kFlagWord are zeroed first.
template <class Visit>
void for_each_flagged(std::uint8_t* flags, std::size_t count, Visit&& visit) {
  clear_flag_tail(flags, count);
  for (std::size_t word = 0; word < count; word += kFlagWord)
    for (std::uint64_t bits = flag_bits(flags + word); bits != 0; bits &= bits - 1)
      visit(word + static_cast<std::size_t>(std::countr_zero(bits)));
}

/// The same visits, two at a time: two(a, b) for consecutive set flags a < b of one word, and
/// one(a) for a word's last set flag when its count is odd. Still in increasing c: for work
/// made on two pairs at once (the force loop's packed square root and division). Always
/// inlined: as a call (GCC 12 made one) the force loop ran 3 % slower.
template <class Two, class One>
[[gnu::always_inline]] inline void for_each_flagged_two(std::uint8_t* flags, std::size_t count, Two&& two, One&& one) {
  clear_flag_tail(flags, count);
  for (std::size_t word = 0; word < count; word += kFlagWord) {
    std::uint64_t bits = flag_bits(flags + word);
    while (bits != 0) {
      const std::size_t a = word + static_cast<std::size_t>(std::countr_zero(bits));
      bits &= bits - 1;
      if (bits == 0) {
        one(a);
        break;
      }
      two(a, word + static_cast<std::size_t>(std::countr_zero(bits)));
      bits &= bits - 1;
    }
  }
}

}  // namespace dilatancy::neighbor
