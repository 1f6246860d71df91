// SHA-256 (FIPS 180-4), for the journal's checksums of a unit's outputs.
#include "pave/batch.hpp"

#include <array>
#include <cstdint>
#include <fstream>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace pave {

namespace {

constexpr std::array<std::uint32_t, 64> kRound{
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

constexpr std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

#if defined(__x86_64__)
// The compression of `blocks` 64-byte blocks with the x86 SHA extensions (Intel's SHA-NI, on AMD
// since Zen): four rounds per pair of sha256rnds2, the schedule by sha256msg1/msg2; the state kept
// as ABEF / CDGH halves. Same digest as compress(); about 5 times as fast.
__attribute__((target("sha,sse4.1,ssse3"))) void
compressWithShaExtensions(std::array<std::uint32_t, 8>& state, const unsigned char* data,
                          std::size_t blocks) {
  const __m128i mask = _mm_set_epi64x(0x0c0d0e0f08090a0bULL, 0x0405060700010203ULL); // big-endian words
  __m128i tmp = _mm_shuffle_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(&state[0])), 0xB1);
  __m128i s1 = _mm_shuffle_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(&state[4])), 0x1B);
  __m128i s0 = _mm_alignr_epi8(tmp, s1, 8); // ABEF
  s1 = _mm_blend_epi16(s1, tmp, 0xF0);      // CDGH
  for (std::size_t b = 0; b < blocks; ++b, data += 64) {
    const __m128i abef = s0, cdgh = s1;
    __m128i m[4];
    for (int k = 0; k < 16; ++k) {
      if (k < 4)
        m[k] = _mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(data + 16 * k)), mask);
      __m128i msg =
          _mm_add_epi32(m[k % 4], _mm_loadu_si128(reinterpret_cast<const __m128i*>(&kRound[4 * k])));
      s1 = _mm_sha256rnds2_epu32(s1, s0, msg);
      if (k >= 3 && k <= 14) {
        __m128i& next = m[(k + 1) % 4];
        next =
            _mm_sha256msg2_epu32(_mm_add_epi32(next, _mm_alignr_epi8(m[k % 4], m[(k + 3) % 4], 4)), m[k % 4]);
      }
      msg = _mm_shuffle_epi32(msg, 0x0E);
      s0 = _mm_sha256rnds2_epu32(s0, s1, msg);
      if (k >= 1 && k <= 12) m[(k + 3) % 4] = _mm_sha256msg1_epu32(m[(k + 3) % 4], m[k % 4]);
    }
    s0 = _mm_add_epi32(s0, abef);
    s1 = _mm_add_epi32(s1, cdgh);
  }
  tmp = _mm_shuffle_epi32(s0, 0x1B);   // FEBA
  s1 = _mm_shuffle_epi32(s1, 0xB1);    // DCHG
  s0 = _mm_blend_epi16(tmp, s1, 0xF0); // DCBA
  s1 = _mm_alignr_epi8(s1, tmp, 8);    // HGFE
  _mm_storeu_si128(reinterpret_cast<__m128i*>(&state[0]), s0);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(&state[4]), s1);
}

bool haveShaExtensions() {
  static const bool have = __builtin_cpu_supports("sha") && __builtin_cpu_supports("sse4.1");
  return have;
}
#else
void compressWithShaExtensions(std::array<std::uint32_t, 8>&, const unsigned char*, std::size_t) {}
bool haveShaExtensions() { return false; }
#endif

class Sha256 {
public:
  explicit Sha256(bool extensions) : extensions_(extensions && haveShaExtensions()) {}

  void update(const unsigned char* data, std::size_t n) {
    length_ += n;
    if (extensions_) { // whole blocks straight from the input, once the block under way is full
      while (n > 0 && used_ > 0) {
        block_[used_++] = *data++, --n;
        if (used_ == block_.size()) compressWithShaExtensions(state_, block_.data(), 1), used_ = 0;
      }
      compressWithShaExtensions(state_, data, n / 64);
      data += n / 64 * 64, n %= 64;
    }
    while (n > 0) {
      const std::size_t take = std::min(n, block_.size() - used_);
      std::copy(data, data + take, block_.begin() + static_cast<std::ptrdiff_t>(used_));
      used_ += take;
      data += take;
      n -= take;
      if (used_ == block_.size()) {
        if (extensions_)
          compressWithShaExtensions(state_, block_.data(), 1);
        else
          compress();
        used_ = 0;
      }
    }
  }

  std::string hex() {
    const std::uint64_t bits = length_ * 8;
    const unsigned char one = 0x80, zero = 0;
    update(&one, 1);
    while (used_ != 56) update(&zero, 1);
    unsigned char size[8];
    for (int i = 0; i < 8; ++i) size[i] = static_cast<unsigned char>(bits >> (56 - 8 * i));
    update(size, 8);
    static const char* digits = "0123456789abcdef";
    std::string out;
    for (const std::uint32_t h : state_)
      for (int shift = 28; shift >= 0; shift -= 4) out += digits[(h >> shift) & 0xf];
    return out;
  }

private:
  void compress() {
    std::array<std::uint32_t, 64> w{};
    for (int i = 0; i < 16; ++i)
      w[i] = std::uint32_t(block_[4 * i]) << 24 | std::uint32_t(block_[4 * i + 1]) << 16 |
             std::uint32_t(block_[4 * i + 2]) << 8 | std::uint32_t(block_[4 * i + 3]);
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::uint32_t a = state_[0], b = state_[1], c = state_[2], d = state_[3], e = state_[4], f = state_[5],
                  g = state_[6], h = state_[7];
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t t1 =
          h + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + kRound[i] + w[i];
      const std::uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
      h = g, g = f, f = e, e = d + t1, d = c, c = b, b = a, a = t1 + t2;
    }
    const std::array<std::uint32_t, 8> v{a, b, c, d, e, f, g, h};
    for (int k = 0; k < 8; ++k) state_[k] += v[k];
  }

  std::array<std::uint32_t, 8> state_{0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                      0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::array<unsigned char, 64> block_{};
  std::size_t used_ = 0;
  std::uint64_t length_ = 0;
  bool extensions_ = false;
};

} // namespace

std::string sha256(std::string_view bytes, bool portable) {
  Sha256 h(!portable);
  h.update(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
  return h.hex();
}

std::string sha256File(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error("batch", file.string(), {}, "cannot read it for its checksum");
  Sha256 h(true);
  std::array<char, 1 << 16> buffer{};
  while (in) {
    in.read(buffer.data(), buffer.size());
    h.update(reinterpret_cast<const unsigned char*>(buffer.data()), static_cast<std::size_t>(in.gcount()));
  }
  return h.hex();
}

} // namespace pave
