#pragma once
// Private: the item codecs of the point-wise LAZ compressors (1 and 2): POINT10, GPSTIME11,
// RGB12 and BYTE, item versions 1 and 2. Each codec keeps the previous item as its context;
// init() starts it from the raw first item of a chunk. Where decoder and encoder mirror each
// other line for line, one template `code` serves both (see arithmetic.hpp).
#include <algorithm>
#include <array>
#include <memory>

#include "arithmetic.hpp"

namespace lisar::laz {

template <class T>
inline T get(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class T>
inline void put(std::uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof v);
}
inline std::int32_t wrapSub(std::int32_t a, std::int32_t b) {
  return std::int32_t(std::uint32_t(a) - std::uint32_t(b));
}
inline std::int32_t wrapAdd(std::int32_t a, std::int32_t b) {
  return std::int32_t(std::uint32_t(a) + std::uint32_t(b));
}

// Context tables of the specification: return number r and number of returns n (3 bits each)
// to one of 16 contexts, and to the level of penetration (n - r, up to 7). Entries outside
// 1 <= r <= n keep files with unusual numbering in their own contexts.
inline constexpr std::uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8},  {14, 0, 1, 3, 6, 10, 10, 9},
    {13, 1, 2, 4, 7, 11, 11, 10},    {12, 3, 4, 5, 8, 12, 12, 11},
    {11, 6, 7, 8, 9, 13, 13, 12},    {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};
inline constexpr std::uint8_t kReturnLevel[8][8] = {
    {0, 1, 2, 3, 4, 5, 6, 7}, {1, 0, 1, 2, 3, 4, 5, 6}, {2, 1, 0, 1, 2, 3, 4, 5},
    {3, 2, 1, 0, 1, 2, 3, 4}, {4, 3, 2, 1, 0, 1, 2, 3}, {5, 4, 3, 2, 1, 0, 1, 2},
    {6, 5, 4, 3, 2, 1, 0, 1}, {7, 6, 5, 4, 3, 2, 1, 0}};

// Median of the last five values, kept sorted by insertion (alternating ends).
struct StreamingMedian5 {
  std::array<std::int32_t, 5> v{};
  bool high = true;
  std::int32_t get() const { return v[2]; }
  void add(std::int32_t x) {
    if (high) {
      if (x < v[2]) {
        v[4] = v[3];
        v[3] = v[2];
        if (x < v[0]) {
          v[2] = v[1];
          v[1] = v[0];
          v[0] = x;
        } else if (x < v[1]) {
          v[2] = v[1];
          v[1] = x;
        } else {
          v[2] = x;
        }
      } else {
        if (x < v[3]) {
          v[4] = v[3];
          v[3] = x;
        } else {
          v[4] = x;
        }
        high = false;
      }
    } else {
      if (v[2] < x) {
        v[0] = v[1];
        v[1] = v[2];
        if (v[4] < x) {
          v[2] = v[3];
          v[3] = v[4];
          v[4] = x;
        } else if (v[3] < x) {
          v[2] = v[3];
          v[3] = x;
        } else {
          v[2] = x;
        }
      } else {
        if (v[1] < x) {
          v[0] = v[1];
          v[1] = x;
        } else {
          v[0] = x;
        }
        high = true;
      }
    }
  }
};

// One item of a point-wise compressed record.
class ItemCodec {
 public:
  virtual ~ItemCodec() = default;
  virtual void init(const std::uint8_t* first) = 0;
  virtual void decode(Decoder& dec, std::uint8_t* item) = 0;
  virtual void encode(Encoder& enc, const std::uint8_t* item) = 0;
};

// Adapter: a codec with one template `code(C&, uint8_t*)` for both directions.
template <class Impl>
class SymmetricItem : public ItemCodec {
 public:
  void decode(Decoder& dec, std::uint8_t* item) override { self().code(dec, item); }
  void encode(Encoder& enc, const std::uint8_t* item) override {
    self().code(enc, const_cast<std::uint8_t*>(item));  // read only when encoding
  }

 private:
  Impl& self() { return static_cast<Impl&>(*this); }
};

// The 20 bytes of a LAS 1.0-1.3 point (formats 0-5) that POINT10 codes.
struct Point10 {
  std::int32_t x = 0, y = 0, z = 0;
  std::uint16_t intensity = 0;
  std::uint8_t bits = 0, classification = 0;
  std::int8_t scanAngle = 0;
  std::uint8_t userData = 0;
  std::uint16_t pointSourceId = 0;
  static Point10 load(const std::uint8_t* p) {
    Point10 q;
    q.x = get<std::int32_t>(p);
    q.y = get<std::int32_t>(p + 4);
    q.z = get<std::int32_t>(p + 8);
    q.intensity = get<std::uint16_t>(p + 12);
    q.bits = p[14];
    q.classification = p[15];
    q.scanAngle = std::int8_t(p[16]);
    q.userData = p[17];
    q.pointSourceId = get<std::uint16_t>(p + 18);
    return q;
  }
  void store(std::uint8_t* p) const {
    put(p, x);
    put(p + 4, y);
    put(p + 8, z);
    put(p + 12, intensity);
    p[14] = bits;
    p[15] = classification;
    p[16] = std::uint8_t(scanAngle);
    p[17] = userData;
    put(p + 18, pointSourceId);
  }
};

class Point10V2 : public SymmetricItem<Point10V2> {
 public:
  void init(const std::uint8_t* first) override {
    last_ = Point10::load(first);
    last_.intensity = 0;  // the intensity context starts from lastIntensity_ (all 0)
    lastIntensity_.fill(0);
    lastHeight_.fill(0);
    for (auto& m : xMedian_) m = {};
    for (auto& m : yMedian_) m = {};
    changed_.init(64);
    for (auto& m : scanAngle_) m.init(256);
    for (auto& m : bitByte_) m.init(256);
    for (auto& m : classification_) m.init(256);
    for (auto& m : userData_) m.init(256);
    icIntensity_.init(16, 4);
    icPointSourceId_.init(16, 1);
    icDx_.init(32, 2);
    icDy_.init(32, 22);
    icZ_.init(32, 20);
  }

  template <class C>
  void code(C& c, std::uint8_t* item) {
    Point10 cur;
    std::uint32_t changed = 0;
    if constexpr (C::kEncode) {
      cur = Point10::load(item);
      const int m = kReturnMap[(cur.bits >> 3) & 7][cur.bits & 7];
      changed = (std::uint32_t(cur.bits != last_.bits) << 5) |
                (std::uint32_t(cur.intensity != lastIntensity_[m]) << 4) |
                (std::uint32_t(cur.classification != last_.classification) << 3) |
                (std::uint32_t(cur.scanAngle != last_.scanAngle) << 2) |
                (std::uint32_t(cur.userData != last_.userData) << 1) |
                std::uint32_t(cur.pointSourceId != last_.pointSourceId);
    }
    changed = c.symbol(changed_, changed);
    int n, m, l;
    if (changed) {
      if (changed & 32) last_.bits = std::uint8_t(c.symbol(bitByte_[last_.bits], cur.bits));
      const int r = last_.bits & 7;
      n = (last_.bits >> 3) & 7;
      m = kReturnMap[n][r];
      l = kReturnLevel[n][r];
      if (changed & 16) {
        last_.intensity = std::uint16_t(
            icIntensity_.code(c, lastIntensity_[m], cur.intensity, std::uint32_t(std::min(m, 3))));
        lastIntensity_[m] = last_.intensity;
      } else {
        last_.intensity = lastIntensity_[m];
      }
      if (changed & 8)
        last_.classification =
            std::uint8_t(c.symbol(classification_[last_.classification], cur.classification));
      if (changed & 4) {
        const std::uint32_t delta = std::uint8_t(cur.scanAngle - last_.scanAngle);
        last_.scanAngle =
            std::int8_t(std::uint8_t(last_.scanAngle) +
                        std::uint8_t(c.symbol(scanAngle_[(last_.bits >> 6) & 1], delta)));
      }
      if (changed & 2)
        last_.userData = std::uint8_t(c.symbol(userData_[last_.userData], cur.userData));
      if (changed & 1)
        last_.pointSourceId =
            std::uint16_t(icPointSourceId_.code(c, last_.pointSourceId, cur.pointSourceId, 0));
    } else {
      const int r = last_.bits & 7;
      n = (last_.bits >> 3) & 7;
      m = kReturnMap[n][r];
      l = kReturnLevel[n][r];
    }
    const std::uint32_t single = n == 1;
    std::int32_t diff = icDx_.code(c, xMedian_[m].get(), wrapSub(cur.x, last_.x), single);
    last_.x = wrapAdd(last_.x, diff);
    xMedian_[m].add(diff);
    std::uint32_t k = icDx_.k();
    diff = icDy_.code(c, yMedian_[m].get(), wrapSub(cur.y, last_.y),
                      single + (k < 20 ? (k & ~1u) : 20));
    last_.y = wrapAdd(last_.y, diff);
    yMedian_[m].add(diff);
    k = (icDx_.k() + icDy_.k()) / 2;
    last_.z = icZ_.code(c, lastHeight_[l], cur.z, single + (k < 18 ? (k & ~1u) : 18));
    lastHeight_[l] = last_.z;
    if constexpr (!C::kEncode) last_.store(item);
  }

 private:
  Point10 last_;
  std::array<std::uint16_t, 16> lastIntensity_{};
  std::array<StreamingMedian5, 16> xMedian_{}, yMedian_{};
  std::array<std::int32_t, 8> lastHeight_{};
  SymbolModel changed_;
  std::array<SymbolModel, 2> scanAngle_;
  std::array<SymbolModel, 256> bitByte_, classification_, userData_;
  IntegerCoder icIntensity_, icPointSourceId_, icDx_, icDy_, icZ_;
};

class Point10V1 : public SymmetricItem<Point10V1> {
 public:
  void init(const std::uint8_t* first) override {
    last_ = Point10::load(first);
    xDiffs_.fill(0);
    yDiffs_.fill(0);
    incr_ = 0;
    changed_.init(64);
    for (auto& m : bitByte_) m.init(256);
    for (auto& m : classification_) m.init(256);
    for (auto& m : userData_) m.init(256);
    icDx_.init(32, 1);
    icDy_.init(32, 20);
    icZ_.init(32, 20);
    icIntensity_.init(16, 1);
    icScanAngle_.init(8, 2);
    icPointSourceId_.init(16, 1);
  }

  template <class C>
  void code(C& c, std::uint8_t* item) {
    Point10 cur;
    if constexpr (C::kEncode) cur = Point10::load(item);
    const std::int32_t xDiff = icDx_.code(c, median3(xDiffs_), wrapSub(cur.x, last_.x), 0);
    last_.x = wrapAdd(last_.x, xDiff);
    std::uint32_t k = icDx_.k();
    const std::int32_t yDiff =
        icDy_.code(c, median3(yDiffs_), wrapSub(cur.y, last_.y), std::min(k, 19u));
    last_.y = wrapAdd(last_.y, yDiff);
    k = (k + icDy_.k()) / 2;
    last_.z = icZ_.code(c, last_.z, cur.z, std::min(k, 19u));
    std::uint32_t changed = 0;
    if constexpr (C::kEncode)
      changed = (std::uint32_t(cur.intensity != last_.intensity) << 5) |
                (std::uint32_t(cur.bits != last_.bits) << 4) |
                (std::uint32_t(cur.classification != last_.classification) << 3) |
                (std::uint32_t(cur.scanAngle != last_.scanAngle) << 2) |
                (std::uint32_t(cur.userData != last_.userData) << 1) |
                std::uint32_t(cur.pointSourceId != last_.pointSourceId);
    changed = c.symbol(changed_, changed);
    if (changed & 32)
      last_.intensity = std::uint16_t(icIntensity_.code(c, last_.intensity, cur.intensity, 0));
    if (changed & 16) last_.bits = std::uint8_t(c.symbol(bitByte_[last_.bits], cur.bits));
    if (changed & 8)
      last_.classification =
          std::uint8_t(c.symbol(classification_[last_.classification], cur.classification));
    if (changed & 4)
      last_.scanAngle =
          std::int8_t(icScanAngle_.code(c, last_.scanAngle, cur.scanAngle, k < 3 ? 1 : 0));
    if (changed & 2)
      last_.userData = std::uint8_t(c.symbol(userData_[last_.userData], cur.userData));
    if (changed & 1)
      last_.pointSourceId =
          std::uint16_t(icPointSourceId_.code(c, last_.pointSourceId, cur.pointSourceId, 0));
    xDiffs_[incr_] = xDiff;
    yDiffs_[incr_] = yDiff;
    incr_ = incr_ == 2 ? 0 : incr_ + 1;
    if constexpr (!C::kEncode) last_.store(item);
  }

 private:
  static std::int32_t median3(const std::array<std::int32_t, 3>& d) {
    if (d[0] < d[1]) {
      if (d[1] < d[2]) return d[1];
      return d[0] < d[2] ? d[2] : d[0];
    }
    if (d[0] < d[2]) return d[0];
    return d[1] < d[2] ? d[2] : d[1];
  }

  Point10 last_;
  std::array<std::int32_t, 3> xDiffs_{}, yDiffs_{};
  int incr_ = 0;
  SymbolModel changed_;
  std::array<SymbolModel, 256> bitByte_, classification_, userData_;
  IntegerCoder icDx_, icDy_, icZ_, icIntensity_, icScanAngle_, icPointSourceId_;
};

// GPS time as the 64-bit integer of its double's bits: differences between successive times
// are coded as 32-bit integers relative to a multiple of the previous difference.
class GpsTime11V1 : public ItemCodec {
 public:
  static constexpr std::uint32_t kMultiMax = 512;
  void init(const std::uint8_t* first) override {
    last_ = get<std::int64_t>(first);
    lastDiff_ = 0;
    extremeCounter_ = 0;
    multi_.init(kMultiMax);
    zeroDiff_.init(3);
    ic_.init(32, 6);
  }
  void decode(Decoder& dec, std::uint8_t* item) override {
    if (lastDiff_ == 0) {
      const std::uint32_t s = dec.symbol(zeroDiff_);
      if (s == 1) {
        lastDiff_ = ic_.code(dec, 0, 0, 0);
        last_ += lastDiff_;
      } else if (s == 2) {
        last_ = std::int64_t(dec.int64());
      }
    } else {
      const std::uint32_t multi = dec.symbol(multi_);
      if (multi < kMultiMax - 2) {
        std::int32_t diff;
        if (multi == 1) {
          diff = ic_.code(dec, lastDiff_, 0, 1);
          lastDiff_ = diff;
          extremeCounter_ = 0;
        } else if (multi == 0) {
          diff = ic_.code(dec, lastDiff_ / 4, 0, 2);
          if (++extremeCounter_ > 3) {
            lastDiff_ = diff;
            extremeCounter_ = 0;
          }
        } else {
          const std::uint32_t ctx = multi < 10 ? 3 : multi < 50 ? 4 : 5;
          diff = ic_.code(dec, wrapMul(lastDiff_, std::int32_t(multi)), 0, ctx);
          if (multi == kMultiMax - 3 && ++extremeCounter_ > 3) {
            lastDiff_ = diff;
            extremeCounter_ = 0;
          }
        }
        last_ += diff;
      } else if (multi < kMultiMax - 1) {
        last_ = std::int64_t(dec.int64());
      }
    }
    put(item, last_);
  }
  void encode(Encoder& enc, const std::uint8_t* item) override {
    const std::int64_t cur = get<std::int64_t>(item);
    const std::int64_t diff64 = std::int64_t(std::uint64_t(cur) - std::uint64_t(last_));
    const auto diff32 = std::int32_t(diff64);
    const bool fits = diff64 == diff32;
    if (lastDiff_ == 0) {
      if (cur == last_) {
        enc.symbol(zeroDiff_, 0);
      } else if (fits) {
        enc.symbol(zeroDiff_, 1);
        ic_.code(enc, 0, diff32, 0);
        lastDiff_ = diff32;
      } else {
        enc.symbol(zeroDiff_, 2);
        enc.int64(std::uint64_t(cur));
      }
    } else if (cur == last_) {
      enc.symbol(multi_, kMultiMax - 1);
    } else if (fits) {
      // clamped before the conversion (a float beyond int32 does not convert)
      const float ratio = std::clamp(float(diff32) / float(lastDiff_) + 0.5f, -1.0f, 1e6f);
      std::int32_t multi = std::int32_t(ratio);
      multi = std::clamp(multi, 0, std::int32_t(kMultiMax - 3));
      enc.symbol(multi_, std::uint32_t(multi));
      if (multi == 1) {
        ic_.code(enc, lastDiff_, diff32, 1);
        lastDiff_ = diff32;
        extremeCounter_ = 0;
      } else if (multi == 0) {
        ic_.code(enc, lastDiff_ / 4, diff32, 2);
        if (++extremeCounter_ > 3) {
          lastDiff_ = diff32;
          extremeCounter_ = 0;
        }
      } else {
        const std::uint32_t ctx = multi < 10 ? 3 : multi < 50 ? 4 : 5;
        ic_.code(enc, wrapMul(lastDiff_, multi), diff32, ctx);
        if (multi == std::int32_t(kMultiMax - 3) && ++extremeCounter_ > 3) {
          lastDiff_ = diff32;
          extremeCounter_ = 0;
        }
      }
    } else {
      enc.symbol(multi_, kMultiMax - 2);
      enc.int64(std::uint64_t(cur));
    }
    last_ = cur;
  }

 private:
  static std::int32_t wrapMul(std::int32_t a, std::int32_t b) {
    return std::int32_t(std::uint32_t(a) * std::uint32_t(b));
  }
  std::int64_t last_ = 0;
  std::int32_t lastDiff_ = 0, extremeCounter_ = 0;
  SymbolModel multi_, zeroDiff_;
  IntegerCoder ic_;
};

// Version 2 keeps four time sequences (interleaved flight lines) and switches between them.
class GpsTime11V2 : public ItemCodec {
 public:
  static constexpr std::int32_t kMulti = 500, kMultiMinus = -10;
  static constexpr std::int32_t kMultiUnchanged = kMulti - kMultiMinus + 1;
  static constexpr std::int32_t kMultiCodeFull = kMulti - kMultiMinus + 2;
  static constexpr std::int32_t kMultiTotal = kMulti - kMultiMinus + 6;

  void init(const std::uint8_t* first) override {
    last_ = next_ = 0;
    times_.fill(0);
    diffs_.fill(0);
    extreme_.fill(0);
    times_[0] = get<std::int64_t>(first);
    multi_.init(kMultiTotal);
    zeroDiff_.init(6);
    ic_.init(32, 9);
  }

  void decode(Decoder& dec, std::uint8_t* item) override {
    decodeOne(dec);
    put(item, times_[last_]);
  }

  void encode(Encoder& enc, const std::uint8_t* item) override {
    encodeOne(enc, get<std::int64_t>(item));
  }

 private:
  static std::int32_t wrapMul(std::int32_t a, std::int32_t b) {
    return std::int32_t(std::uint32_t(a) * std::uint32_t(b));
  }
  // A jump to a new sequence: the high 32 bits relative to the current sequence's, the low
  // 32 bits raw.
  void decodeFull(Decoder& dec) {
    next_ = (next_ + 1) & 3;
    const std::int32_t high = ic_.code(dec, std::int32_t(times_[last_] >> 32), 0, 8);
    times_[next_] = std::int64_t((std::uint64_t(std::uint32_t(high)) << 32) | dec.int32());
    last_ = next_;
    diffs_[last_] = 0;
    extreme_[last_] = 0;
  }
  void countExtreme(std::int32_t diff) {
    if (++extreme_[last_] > 3) {
      diffs_[last_] = diff;
      extreme_[last_] = 0;
    }
  }

  void decodeOne(Decoder& dec) {
    for (int guard = 0; guard < 8; ++guard) {  // a sequence switch re-reads the time
      if (diffs_[last_] == 0) {
        const std::int32_t s = std::int32_t(dec.symbol(zeroDiff_));
        if (s == 1) {
          diffs_[last_] = ic_.code(dec, 0, 0, 0);
          times_[last_] += diffs_[last_];
          extreme_[last_] = 0;
        } else if (s == 2) {
          decodeFull(dec);
        } else if (s > 2) {
          last_ = (last_ + unsigned(s) - 2) & 3;
          continue;
        }
        return;
      }
      std::int32_t multi = std::int32_t(dec.symbol(multi_));
      if (multi == 1) {
        times_[last_] += ic_.code(dec, diffs_[last_], 0, 1);
        extreme_[last_] = 0;
      } else if (multi < kMultiUnchanged) {
        std::int32_t diff;
        if (multi == 0) {
          diff = ic_.code(dec, 0, 0, 7);
          countExtreme(diff);
        } else if (multi < kMulti) {
          diff = ic_.code(dec, wrapMul(multi, diffs_[last_]), 0, multi < 10 ? 2 : 3);
        } else if (multi == kMulti) {
          diff = ic_.code(dec, wrapMul(multi, diffs_[last_]), 0, 4);
          countExtreme(diff);
        } else {
          multi = kMulti - multi;
          if (multi > kMultiMinus) {
            diff = ic_.code(dec, wrapMul(multi, diffs_[last_]), 0, 5);
          } else {
            diff = ic_.code(dec, wrapMul(kMultiMinus, diffs_[last_]), 0, 6);
            countExtreme(diff);
          }
        }
        times_[last_] += diff;
      } else if (multi == kMultiCodeFull) {
        decodeFull(dec);
      } else if (multi > kMultiCodeFull) {
        last_ = (last_ + unsigned(multi - kMultiCodeFull)) & 3;
        continue;
      }
      return;
    }
    throw StreamError("corrupt GPS time stream (endless sequence switches)");
  }

  // Index of another sequence whose last time is within 32 bits of t, or 0.
  unsigned otherSequence(std::int64_t t) const {
    for (unsigned i = 1; i < 4; ++i) {
      const std::int64_t d =
          std::int64_t(std::uint64_t(t) - std::uint64_t(times_[(last_ + i) & 3]));
      if (d == std::int32_t(d)) return i;
    }
    return 0;
  }
  void encodeFull(Encoder& enc, std::int64_t t) {
    ic_.code(enc, std::int32_t(times_[last_] >> 32), std::int32_t(t >> 32), 8);
    enc.int32(std::uint32_t(t));
    next_ = (next_ + 1) & 3;
    last_ = next_;
    diffs_[last_] = 0;
    extreme_[last_] = 0;
  }

  void encodeOne(Encoder& enc, std::int64_t t) {
    for (;;) {
      const std::int64_t d64 = std::int64_t(std::uint64_t(t) - std::uint64_t(times_[last_]));
      const auto d32 = std::int32_t(d64);
      const bool fits = d64 == d32;
      if (diffs_[last_] == 0) {
        if (t == times_[last_]) {
          enc.symbol(zeroDiff_, 0);
          return;
        }
        if (fits) {
          enc.symbol(zeroDiff_, 1);
          ic_.code(enc, 0, d32, 0);
          diffs_[last_] = d32;
          extreme_[last_] = 0;
        } else if (const unsigned i = otherSequence(t)) {
          enc.symbol(zeroDiff_, i + 2);
          last_ = (last_ + i) & 3;
          continue;
        } else {
          enc.symbol(zeroDiff_, 2);
          encodeFull(enc, t);
        }
        times_[last_] = t;
        return;
      }
      if (t == times_[last_]) {
        enc.symbol(multi_, kMultiUnchanged);
        return;
      }
      if (fits) {
        const float ratio = std::clamp(float(d32) / float(diffs_[last_]), -1e6f, 1e6f);
        const std::int32_t multi =
            ratio >= 0 ? std::int32_t(ratio + 0.5f) : std::int32_t(ratio - 0.5f);
        if (multi == 1) {
          enc.symbol(multi_, 1);
          ic_.code(enc, diffs_[last_], d32, 1);
          extreme_[last_] = 0;
        } else if (multi > 0) {
          if (multi < kMulti) {
            enc.symbol(multi_, std::uint32_t(multi));
            ic_.code(enc, wrapMul(multi, diffs_[last_]), d32, multi < 10 ? 2 : 3);
          } else {
            enc.symbol(multi_, kMulti);
            ic_.code(enc, wrapMul(kMulti, diffs_[last_]), d32, 4);
            countExtreme(d32);
          }
        } else if (multi < 0) {
          if (multi > kMultiMinus) {
            enc.symbol(multi_, std::uint32_t(kMulti - multi));
            ic_.code(enc, wrapMul(multi, diffs_[last_]), d32, 5);
          } else {
            enc.symbol(multi_, std::uint32_t(kMulti - kMultiMinus));
            ic_.code(enc, wrapMul(kMultiMinus, diffs_[last_]), d32, 6);
            countExtreme(d32);
          }
        } else {
          enc.symbol(multi_, 0);
          ic_.code(enc, 0, d32, 7);
          countExtreme(d32);
        }
      } else if (const unsigned i = otherSequence(t)) {
        enc.symbol(multi_, std::uint32_t(kMultiCodeFull) + i);
        last_ = (last_ + i) & 3;
        continue;
      } else {
        enc.symbol(multi_, kMultiCodeFull);
        encodeFull(enc, t);
      }
      times_[last_] = t;
      return;
    }
  }

  unsigned last_ = 0, next_ = 0;
  std::array<std::int64_t, 4> times_{};
  std::array<std::int32_t, 4> diffs_{}, extreme_{};
  SymbolModel multi_, zeroDiff_;
  IntegerCoder ic_;
};

struct Rgb {
  std::uint16_t r = 0, g = 0, b = 0;
  static Rgb load(const std::uint8_t* p) {
    return {get<std::uint16_t>(p), get<std::uint16_t>(p + 2), get<std::uint16_t>(p + 4)};
  }
  void store(std::uint8_t* p) const {
    put(p, r);
    put(p + 2, g);
    put(p + 4, b);
  }
};

// Which of the six colour bytes changed (bits 0-5).
inline std::uint32_t rgbChangedBytes(const Rgb& cur, const Rgb& last) {
  return std::uint32_t((last.r & 0xFF) != (cur.r & 0xFF)) |
         (std::uint32_t((last.r & 0xFF00) != (cur.r & 0xFF00)) << 1) |
         (std::uint32_t((last.g & 0xFF) != (cur.g & 0xFF)) << 2) |
         (std::uint32_t((last.g & 0xFF00) != (cur.g & 0xFF00)) << 3) |
         (std::uint32_t((last.b & 0xFF) != (cur.b & 0xFF)) << 4) |
         (std::uint32_t((last.b & 0xFF00) != (cur.b & 0xFF00)) << 5);
}

class Rgb12V1 : public SymmetricItem<Rgb12V1> {
 public:
  void init(const std::uint8_t* first) override {
    last_ = Rgb::load(first);
    byteUsed_.init(64);
    ic_.init(8, 6);
  }
  template <class C>
  void code(C& c, std::uint8_t* item) {
    Rgb cur;
    if constexpr (C::kEncode) cur = Rgb::load(item);
    const std::uint32_t sym = c.symbol(byteUsed_, C::kEncode ? rgbChangedBytes(cur, last_) : 0);
    std::uint16_t* lastChannel[3] = {&last_.r, &last_.g, &last_.b};
    const std::uint16_t curChannel[3] = {cur.r, cur.g, cur.b};
    for (int ch = 0; ch < 3; ++ch) {
      std::uint16_t& v = *lastChannel[ch];
      std::uint32_t lo = v & 0xFF, hi = v >> 8;
      if (sym & (1u << (2 * ch)))
        lo = std::uint32_t(ic_.code(c, std::int32_t(lo), curChannel[ch] & 0xFF, 2 * ch)) & 0xFF;
      if (sym & (2u << (2 * ch)))
        hi = std::uint32_t(ic_.code(c, std::int32_t(hi), curChannel[ch] >> 8, 2 * ch + 1)) & 0xFF;
      v = std::uint16_t(lo | (hi << 8));
    }
    if constexpr (!C::kEncode) last_.store(item);
  }

 private:
  Rgb last_;
  SymbolModel byteUsed_;
  IntegerCoder ic_;
};

// Version 2: green and blue are predicted from red's change; bit 6 says the colour is not grey.
struct Rgb12V2Models {
  SymbolModel byteUsed{128}, redLow{256}, redHigh{256}, greenLow{256}, greenHigh{256}, blueLow{256},
      blueHigh{256};
};
inline std::uint8_t clampByte(int v) { return std::uint8_t(std::clamp(v, 0, 255)); }

inline Rgb decodeRgb12V2(Decoder& dec, Rgb12V2Models& m, const Rgb& last) {
  const std::uint32_t sym = dec.symbol(m.byteUsed);
  Rgb out;
  if (sym & 1)
    out.r = std::uint8_t(dec.symbol(m.redLow) + (last.r & 0xFF));
  else
    out.r = last.r & 0xFF;
  if (sym & 2)
    out.r |= std::uint16_t(std::uint8_t(dec.symbol(m.redHigh) + (last.r >> 8)) << 8);
  else
    out.r |= last.r & 0xFF00;
  if (sym & 64) {
    int diff = (out.r & 0xFF) - (last.r & 0xFF);
    if (sym & 4)
      out.g = std::uint8_t(dec.symbol(m.greenLow) + clampByte(diff + (last.g & 0xFF)));
    else
      out.g = last.g & 0xFF;
    if (sym & 16) {
      diff = (diff + (out.g & 0xFF) - (last.g & 0xFF)) / 2;
      out.b = std::uint8_t(dec.symbol(m.blueLow) + clampByte(diff + (last.b & 0xFF)));
    } else {
      out.b = last.b & 0xFF;
    }
    diff = (out.r >> 8) - (last.r >> 8);
    if (sym & 8)
      out.g |= std::uint16_t(std::uint8_t(dec.symbol(m.greenHigh) + clampByte(diff + (last.g >> 8)))
                             << 8);
    else
      out.g |= last.g & 0xFF00;
    if (sym & 32) {
      diff = (diff + (out.g >> 8) - (last.g >> 8)) / 2;
      out.b |= std::uint16_t(std::uint8_t(dec.symbol(m.blueHigh) + clampByte(diff + (last.b >> 8)))
                             << 8);
    } else {
      out.b |= last.b & 0xFF00;
    }
  } else {
    out.g = out.b = out.r;
  }
  return out;
}

inline void encodeRgb12V2(Encoder& enc, Rgb12V2Models& m, const Rgb& cur, const Rgb& last) {
  const bool colour = (cur.r & 0xFF) != (cur.g & 0xFF) || (cur.r & 0xFF) != (cur.b & 0xFF) ||
                      (cur.r & 0xFF00) != (cur.g & 0xFF00) || (cur.r & 0xFF00) != (cur.b & 0xFF00);
  const std::uint32_t sym = rgbChangedBytes(cur, last) | (std::uint32_t(colour) << 6);
  enc.symbol(m.byteUsed, sym);
  int diffLow = 0, diffHigh = 0;
  if (sym & 1) {
    diffLow = (cur.r & 0xFF) - (last.r & 0xFF);
    enc.symbol(m.redLow, std::uint8_t(diffLow));
  }
  if (sym & 2) {
    diffHigh = (cur.r >> 8) - (last.r >> 8);
    enc.symbol(m.redHigh, std::uint8_t(diffHigh));
  }
  if (sym & 64) {
    if (sym & 4)
      enc.symbol(m.greenLow, std::uint8_t((cur.g & 0xFF) - clampByte(diffLow + (last.g & 0xFF))));
    if (sym & 16) {
      diffLow = (diffLow + (cur.g & 0xFF) - (last.g & 0xFF)) / 2;
      enc.symbol(m.blueLow, std::uint8_t((cur.b & 0xFF) - clampByte(diffLow + (last.b & 0xFF))));
    }
    if (sym & 8)
      enc.symbol(m.greenHigh, std::uint8_t((cur.g >> 8) - clampByte(diffHigh + (last.g >> 8))));
    if (sym & 32) {
      diffHigh = (diffHigh + (cur.g >> 8) - (last.g >> 8)) / 2;
      enc.symbol(m.blueHigh, std::uint8_t((cur.b >> 8) - clampByte(diffHigh + (last.b >> 8))));
    }
  }
}

class Rgb12V2 : public ItemCodec {
 public:
  void init(const std::uint8_t* first) override {
    last_ = Rgb::load(first);
    models_ = Rgb12V2Models();
  }
  void decode(Decoder& dec, std::uint8_t* item) override {
    last_ = decodeRgb12V2(dec, models_, last_);
    last_.store(item);
  }
  void encode(Encoder& enc, const std::uint8_t* item) override {
    const Rgb cur = Rgb::load(item);
    encodeRgb12V2(enc, models_, cur, last_);
    last_ = cur;
  }

 private:
  Rgb last_;
  Rgb12V2Models models_;
};

// Extra bytes: version 2 models each byte's difference to the previous point's.
class ByteV2 : public SymmetricItem<ByteV2> {
 public:
  explicit ByteV2(int count) : last_(std::size_t(count)), models_(std::size_t(count)) {}
  void init(const std::uint8_t* first) override {
    std::memcpy(last_.data(), first, last_.size());
    for (auto& m : models_) m.init(256);
  }
  template <class C>
  void code(C& c, std::uint8_t* item) {
    for (std::size_t i = 0; i < last_.size(); ++i) {
      const std::uint32_t diff =
          c.symbol(models_[i], C::kEncode ? std::uint8_t(item[i] - last_[i]) : 0u);
      last_[i] = std::uint8_t(last_[i] + diff);
    }
    if constexpr (!C::kEncode) std::memcpy(item, last_.data(), last_.size());
  }

 private:
  std::vector<std::uint8_t> last_;
  std::vector<SymbolModel> models_;
};

// Version 1 codes each byte with the integer coder, the previous byte as prediction.
class ByteV1 : public SymmetricItem<ByteV1> {
 public:
  explicit ByteV1(int count) : last_(std::size_t(count)) {}
  void init(const std::uint8_t* first) override {
    std::memcpy(last_.data(), first, last_.size());
    ic_.init(8, std::uint32_t(last_.size()));
  }
  template <class C>
  void code(C& c, std::uint8_t* item) {
    for (std::size_t i = 0; i < last_.size(); ++i)
      last_[i] = std::uint8_t(ic_.code(c, last_[i], C::kEncode ? item[i] : 0, std::uint32_t(i)));
    if constexpr (!C::kEncode) std::memcpy(item, last_.data(), last_.size());
  }

 private:
  std::vector<std::uint8_t> last_;
  IntegerCoder ic_;
};

}  // namespace lisar::laz
