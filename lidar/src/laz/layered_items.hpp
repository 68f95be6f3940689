#pragma once
// Private: the layered chunked compressor (3) for LAS 1.4 point formats 6-10: POINT14, RGB14,
// RGBNIR14 and BYTE14 (item version 3). A chunk is the raw first record, the point count, the
// byte size of every layer, then the layers: each field group has its own arithmetic stream,
// and each of the four scanner channels its own models and previous point. An empty layer
// means the field never changed in the chunk.
#include <array>
#include <memory>
#include <vector>

#include "arithmetic.hpp"
#include "laz.hpp"
#include "pointwise_items.hpp"

namespace lisar::laz {

inline constexpr std::uint8_t kReturnMap6[16][16] = {
    {0, 1, 2, 3, 4, 5, 3, 4, 4, 5, 5, 5, 5, 5, 5, 5},
    {1, 0, 1, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3},
    {2, 1, 2, 4, 4, 4, 4, 4, 4, 4, 4, 3, 3, 3, 3, 3},
    {3, 3, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {3, 3, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5}};
inline std::uint8_t returnLevel8(int n, int r) {
  const int d = n > r ? n - r : r - n;
  return std::uint8_t(d > 7 ? 7 : d);  // |n - r| capped at 7 (the table of the specification)
}

// The 30 bytes of a point format 6-10 record that POINT14 codes.
struct Point14 {
  std::int32_t x = 0, y = 0, z = 0;
  std::uint16_t intensity = 0;
  std::uint8_t returns = 0;  // return number (low 4 bits), number of returns (high 4 bits)
  std::uint8_t flags = 0;    // class flags (0-3), scanner channel (4-5), scan dir (6), edge (7)
  std::uint8_t classification = 0, userData = 0;
  std::uint16_t scanAngle = 0, pointSourceId = 0;
  std::int64_t gpsTime = 0;  // the double's bits
  bool gpsChanged = false;   // context only, not stored

  int r() const { return returns & 15; }
  int n() const { return returns >> 4; }
  int channel() const { return (flags >> 4) & 3; }
  // Class flags, scan direction and edge as one 6-bit symbol.
  std::uint32_t flagSymbol() const {
    return std::uint32_t((flags & 15) | (((flags >> 6) & 1) << 4) | (((flags >> 7) & 1) << 5));
  }
  static Point14 load(const std::uint8_t* p) {
    Point14 q;
    q.x = get<std::int32_t>(p);
    q.y = get<std::int32_t>(p + 4);
    q.z = get<std::int32_t>(p + 8);
    q.intensity = get<std::uint16_t>(p + 12);
    q.returns = p[14];
    q.flags = p[15];
    q.classification = p[16];
    q.userData = p[17];
    q.scanAngle = get<std::uint16_t>(p + 18);
    q.pointSourceId = get<std::uint16_t>(p + 20);
    q.gpsTime = get<std::int64_t>(p + 22);
    return q;
  }
  void store(std::uint8_t* p) const {
    put(p, x);
    put(p + 4, y);
    put(p + 8, z);
    put(p + 12, intensity);
    p[14] = returns;
    p[15] = flags;
    p[16] = classification;
    p[17] = userData;
    put(p + 18, scanAngle);
    put(p + 20, pointSourceId);
    put(p + 22, gpsTime);
  }
};

// A model created on first use (a fresh model is the same whenever it is created).
class LazyModel {
 public:
  explicit LazyModel(std::uint32_t symbols = 256) : symbols_(symbols) {}
  LazyModel(const LazyModel& o) : symbols_(o.symbols_) {}  // a copy starts fresh
  LazyModel& operator=(const LazyModel& o) {
    symbols_ = o.symbols_;
    m_.reset();
    return *this;
  }
  SymbolModel& get() {
    if (!m_) m_ = std::make_unique<SymbolModel>(symbols_);
    return *m_;
  }
  void reset() { m_.reset(); }

 private:
  std::uint32_t symbols_;
  std::unique_ptr<SymbolModel> m_;
};

// The nine layers of POINT14, in file order.
enum Layer14 {
  kXy,
  kZ,
  kClass,
  kFlags,
  kIntensity,
  kScanAngle,
  kUserData,
  kSource,
  kGps,
  kLayers14
};

class Point14Codec {
 public:
  static constexpr std::int32_t kMulti = 500, kMultiMinus = -10;
  static constexpr std::int32_t kMultiCodeFull = kMulti - kMultiMinus + 1;
  static constexpr std::int32_t kMultiTotal = kMulti - kMultiMinus + 5;

  struct Context {
    bool unused = true;
    Point14 last;
    std::array<std::uint16_t, 8> lastIntensity{};
    std::array<StreamingMedian5, 12> xMedian{}, yMedian{};
    std::array<std::int32_t, 8> lastZ{};
    std::array<SymbolModel, 8> changed;
    SymbolModel scannerChannel{3}, returnNumberGpsSame{13}, gpsMulti{kMultiTotal}, gpsNoDiff{5};
    std::vector<LazyModel> numberOfReturns, returnNumber, classification, flags, userData;
    IntegerCoder dx{32, 2}, dy{32, 22}, z{32, 20}, intensity{16, 4}, scanAngle{16, 2},
        sourceId{16, 1}, gps{32, 9};
    unsigned gpsLast = 0, gpsNext = 0;
    std::array<std::int64_t, 4> gpsTimes{};
    std::array<std::int32_t, 4> gpsDiffs{}, gpsExtreme{};

    Context() {
      for (auto& m : changed) m.init(128);
      numberOfReturns.assign(16, LazyModel(16));
      returnNumber.assign(16, LazyModel(16));
      classification.assign(64, LazyModel(256));
      flags.assign(64, LazyModel(64));
      userData.assign(64, LazyModel(256));
    }
    // Starts the context from a previous point (models fresh).
    void start(const Point14& from) {
      *this = Context();
      unused = false;
      last = from;
      last.gpsChanged = false;
      lastIntensity.fill(from.intensity);
      lastZ.fill(from.z);
      gpsTimes[0] = from.gpsTime;
    }
  };

  Point14Codec() : contexts_(std::make_unique<std::array<Context, 4>>()) {}

  std::array<std::uint32_t, kLayers14> layerSizes{};
  std::array<bool, kLayers14> present{};  // decoding: the layer has bytes; encoding: changed
  std::array<Decoder, kLayers14> dec;
  std::array<std::vector<std::uint8_t>, kLayers14> encoded;

  // First record of a chunk; returns its scanner channel (the context of the other items).
  int init(const std::uint8_t* first) {
    for (auto& c : *contexts_) c.unused = true;
    const Point14 p = Point14::load(first);
    current_ = p.channel();
    (*contexts_)[current_].start(p);
    return current_;
  }

  static unsigned lastPointReturn(const Point14& last) {
    return unsigned(last.r() == 1) + (last.r() >= last.n() ? 2u : 0u) + (last.gpsChanged ? 4u : 0u);
  }

  int decode(std::uint8_t* item) {
    Context* c = &(*contexts_)[current_];
    Decoder& xy = dec[kXy];
    const std::uint32_t changed = xy.symbol(c->changed[lastPointReturn(c->last)]);
    if (changed & 64) {  // scanner channel changed
      const std::uint32_t diff = xy.symbol(c->scannerChannel);
      const int channel = int((unsigned(current_) + diff + 1) % 4);
      Context& next = (*contexts_)[channel];
      if (next.unused) next.start(c->last);
      current_ = channel;
      c = &next;
      c->last.flags = std::uint8_t((c->last.flags & ~0x30) | (channel << 4));
    }
    Point14& last = c->last;
    const bool sourceChanged = changed & 32, gpsChanged = changed & 16, scanChanged = changed & 8;
    const int lastN = last.n(), lastR = last.r();
    const int n = (changed & 4) ? int(xy.symbol(c->numberOfReturns[lastN].get())) : lastN;
    int r;
    switch (changed & 3) {
      case 0:
        r = lastR;
        break;
      case 1:
        r = (lastR + 1) % 16;
        break;
      case 2:
        r = (lastR + 15) % 16;
        break;
      default:
        r = gpsChanged ? int(xy.symbol(c->returnNumber[lastR].get()))
                       : (lastR + int(xy.symbol(c->returnNumberGpsSame)) + 2) % 16;
    }
    last.returns = std::uint8_t(r | (n << 4));
    codeCoordinates(xy, *c, n, r, gpsChanged, 0, 0);
    const unsigned cpr = (r == 1 ? 2u : 0u) + (r >= n ? 1u : 0u);
    if (present[kZ]) {
      const std::uint32_t k = (c->dx.k() + c->dy.k()) / 2;
      const int l = returnLevel8(n, r);
      last.z =
          c->z.code(dec[kZ], c->lastZ[l], 0, std::uint32_t(n == 1) + (k < 18 ? (k & ~1u) : 18));
      c->lastZ[l] = last.z;
    }
    if (present[kClass]) {
      const unsigned ccc = ((last.classification & 0x1Fu) << 1) + (cpr == 3 ? 1u : 0u);
      last.classification = std::uint8_t(dec[kClass].symbol(c->classification[ccc].get()));
    }
    if (present[kFlags]) {
      const std::uint32_t f = dec[kFlags].symbol(c->flags[last.flagSymbol()].get());
      last.flags = std::uint8_t((((f >> 5) & 1) << 7) | (((f >> 4) & 1) << 6) |
                                (last.flags & 0x30) | (f & 15));
    }
    if (present[kIntensity]) {
      const unsigned idx = (cpr << 1) | unsigned(gpsChanged);
      last.intensity =
          std::uint16_t(c->intensity.code(dec[kIntensity], c->lastIntensity[idx], 0, cpr));
      c->lastIntensity[idx] = last.intensity;
    }
    if (present[kScanAngle] && scanChanged)
      last.scanAngle =
          std::uint16_t(c->scanAngle.code(dec[kScanAngle], last.scanAngle, 0, gpsChanged));
    if (present[kUserData])
      last.userData = std::uint8_t(dec[kUserData].symbol(c->userData[last.userData / 4].get()));
    if (present[kSource] && sourceChanged)
      last.pointSourceId = std::uint16_t(c->sourceId.code(dec[kSource], last.pointSourceId, 0, 0));
    if (present[kGps] && gpsChanged) {
      decodeGps(*c);
      last.gpsTime = c->gpsTimes[c->gpsLast];
    }
    last.gpsChanged = gpsChanged;
    last.store(item);
    return current_;
  }

  int encode(Encoder* enc, const std::uint8_t* item) {
    const Point14 cur = Point14::load(item);
    Context* c = &(*contexts_)[current_];
    const unsigned lpr = lastPointReturn(c->last);
    const int channel = cur.channel();
    const bool channelChanged = channel != current_;
    // Compared with the last point of the same channel once that channel has been seen.
    const Point14* last = &c->last;
    if (channelChanged && !(*contexts_)[channel].unused) last = &(*contexts_)[channel].last;
    const bool sourceChanged = last->pointSourceId != cur.pointSourceId;
    const bool gpsChanged = last->gpsTime != cur.gpsTime;
    const bool scanChanged = last->scanAngle != cur.scanAngle;
    const int lastN = last->n(), lastR = last->r(), n = cur.n(), r = cur.r();
    std::uint32_t changed = (std::uint32_t(channelChanged) << 6) |
                            (std::uint32_t(sourceChanged) << 5) | (std::uint32_t(gpsChanged) << 4) |
                            (std::uint32_t(scanChanged) << 3) | (std::uint32_t(n != lastN) << 2);
    if (r != lastR) changed |= r == (lastR + 1) % 16 ? 1 : r == (lastR + 15) % 16 ? 2 : 3;
    Encoder& xy = enc[kXy];
    xy.symbol(c->changed[lpr], changed);
    if (channelChanged) {
      const int diff = channel - current_;
      xy.symbol(c->scannerChannel, std::uint32_t(diff > 0 ? diff - 1 : diff + 3));
      Context& next = (*contexts_)[channel];
      if (next.unused) {
        next.start(c->last);
        last = &next.last;
      }
      current_ = channel;
      c = &next;
    }
    const Point14 prev = *last;
    if (changed & 4) xy.symbol(c->numberOfReturns[lastN].get(), std::uint32_t(n));
    if ((changed & 3) == 3) {
      if (gpsChanged) {
        xy.symbol(c->returnNumber[lastR].get(), std::uint32_t(r));
      } else {
        const int diff = r - lastR;
        xy.symbol(c->returnNumberGpsSame, std::uint32_t(diff > 1 ? diff - 2 : diff + 14));
      }
    }
    codeCoordinatesEncode(xy, *c, prev, cur, gpsChanged);
    const unsigned cpr = (r == 1 ? 2u : 0u) + (r >= n ? 1u : 0u);
    {
      const std::uint32_t k = (c->dx.k() + c->dy.k()) / 2;
      const int l = returnLevel8(n, r);
      c->z.code(enc[kZ], c->lastZ[l], cur.z, std::uint32_t(n == 1) + (k < 18 ? (k & ~1u) : 18));
      c->lastZ[l] = cur.z;
      present[kZ] = true;
    }
    const unsigned ccc = ((prev.classification & 0x1Fu) << 1) + (cpr == 3 ? 1u : 0u);
    enc[kClass].symbol(c->classification[ccc].get(), cur.classification);
    present[kClass] = present[kClass] || cur.classification != prev.classification;
    enc[kFlags].symbol(c->flags[prev.flagSymbol()].get(), cur.flagSymbol());
    present[kFlags] = present[kFlags] || cur.flagSymbol() != prev.flagSymbol();
    const unsigned idx = (cpr << 1) | unsigned(gpsChanged);
    c->intensity.code(enc[kIntensity], c->lastIntensity[idx], cur.intensity, cpr);
    c->lastIntensity[idx] = cur.intensity;
    present[kIntensity] = present[kIntensity] || cur.intensity != prev.intensity;
    if (scanChanged) {
      c->scanAngle.code(enc[kScanAngle], prev.scanAngle, cur.scanAngle, gpsChanged);
      present[kScanAngle] = true;
    }
    enc[kUserData].symbol(c->userData[prev.userData / 4].get(), cur.userData);
    present[kUserData] = present[kUserData] || cur.userData != prev.userData;
    if (sourceChanged) {
      c->sourceId.code(enc[kSource], prev.pointSourceId, cur.pointSourceId, 0);
      present[kSource] = true;
    }
    c->last = cur;
    c->last.gpsChanged = gpsChanged;
    if (gpsChanged) {
      encodeGps(enc[kGps], *c, cur.gpsTime);
      present[kGps] = true;
    }
    return current_;
  }

 private:
  void codeCoordinates(Decoder& xy, Context& c, int n, int r, bool gpsChanged, int, int) {
    const unsigned idx = (unsigned(kReturnMap6[n][r]) << 1) | unsigned(gpsChanged);
    std::int32_t diff = c.dx.code(xy, c.xMedian[idx].get(), 0, n == 1);
    c.last.x = wrapAdd(c.last.x, diff);
    c.xMedian[idx].add(diff);
    const std::uint32_t k = c.dx.k();
    diff =
        c.dy.code(xy, c.yMedian[idx].get(), 0, std::uint32_t(n == 1) + (k < 20 ? (k & ~1u) : 20));
    c.last.y = wrapAdd(c.last.y, diff);
    c.yMedian[idx].add(diff);
  }
  void codeCoordinatesEncode(Encoder& xy, Context& c, const Point14& prev, const Point14& cur,
                             bool gpsChanged) {
    const int n = cur.n(), r = cur.r();
    const unsigned idx = (unsigned(kReturnMap6[n][r]) << 1) | unsigned(gpsChanged);
    std::int32_t diff = wrapSub(cur.x, prev.x);
    c.dx.code(xy, c.xMedian[idx].get(), diff, n == 1);
    c.xMedian[idx].add(diff);
    const std::uint32_t k = c.dx.k();
    diff = wrapSub(cur.y, prev.y);
    c.dy.code(xy, c.yMedian[idx].get(), diff, std::uint32_t(n == 1) + (k < 20 ? (k & ~1u) : 20));
    c.yMedian[idx].add(diff);
  }

  static std::int32_t wrapMul(std::int32_t a, std::int32_t b) {
    return std::int32_t(std::uint32_t(a) * std::uint32_t(b));
  }
  static void countExtreme(Context& c, std::int32_t diff) {
    if (++c.gpsExtreme[c.gpsLast] > 3) {
      c.gpsDiffs[c.gpsLast] = diff;
      c.gpsExtreme[c.gpsLast] = 0;
    }
  }
  void decodeFull(Context& c) {
    Decoder& d = dec[kGps];
    c.gpsNext = (c.gpsNext + 1) & 3;
    const std::int32_t high = c.gps.code(d, std::int32_t(c.gpsTimes[c.gpsLast] >> 32), 0, 8);
    c.gpsTimes[c.gpsNext] = std::int64_t((std::uint64_t(std::uint32_t(high)) << 32) | d.int32());
    c.gpsLast = c.gpsNext;
    c.gpsDiffs[c.gpsLast] = 0;
    c.gpsExtreme[c.gpsLast] = 0;
  }
  void decodeGps(Context& c) {
    Decoder& d = dec[kGps];
    for (int guard = 0; guard < 8; ++guard) {
      const unsigned s = c.gpsLast;
      if (c.gpsDiffs[s] == 0) {
        const std::int32_t multi = std::int32_t(d.symbol(c.gpsNoDiff));
        if (multi == 0) {
          c.gpsDiffs[s] = c.gps.code(d, 0, 0, 0);
          c.gpsTimes[s] += c.gpsDiffs[s];
          c.gpsExtreme[s] = 0;
        } else if (multi == 1) {
          decodeFull(c);
        } else {
          c.gpsLast = (s + unsigned(multi) - 1) & 3;
          continue;
        }
        return;
      }
      std::int32_t multi = std::int32_t(d.symbol(c.gpsMulti));
      if (multi == 1) {
        c.gpsTimes[s] += c.gps.code(d, c.gpsDiffs[s], 0, 1);
        c.gpsExtreme[s] = 0;
      } else if (multi < kMultiCodeFull) {
        std::int32_t diff;
        if (multi == 0) {
          diff = c.gps.code(d, 0, 0, 7);
          countExtreme(c, diff);
        } else if (multi < kMulti) {
          diff = c.gps.code(d, wrapMul(multi, c.gpsDiffs[s]), 0, multi < 10 ? 2 : 3);
        } else if (multi == kMulti) {
          diff = c.gps.code(d, wrapMul(kMulti, c.gpsDiffs[s]), 0, 4);
          countExtreme(c, diff);
        } else {
          multi = kMulti - multi;
          if (multi > kMultiMinus) {
            diff = c.gps.code(d, wrapMul(multi, c.gpsDiffs[s]), 0, 5);
          } else {
            diff = c.gps.code(d, wrapMul(kMultiMinus, c.gpsDiffs[s]), 0, 6);
            countExtreme(c, diff);
          }
        }
        c.gpsTimes[s] += diff;
      } else if (multi == kMultiCodeFull) {
        decodeFull(c);
      } else {
        c.gpsLast = (s + unsigned(multi - kMultiCodeFull)) & 3;
        continue;
      }
      return;
    }
    throw StreamError("corrupt GPS time layer (endless sequence switches)");
  }

  static unsigned otherSequence(const Context& c, std::int64_t t) {
    for (unsigned i = 1; i < 4; ++i) {
      const std::int64_t d =
          std::int64_t(std::uint64_t(t) - std::uint64_t(c.gpsTimes[(c.gpsLast + i) & 3]));
      if (d == std::int32_t(d)) return i;
    }
    return 0;
  }
  static void encodeFull(Encoder& e, Context& c, std::int64_t t) {
    c.gps.code(e, std::int32_t(c.gpsTimes[c.gpsLast] >> 32), std::int32_t(t >> 32), 8);
    e.int32(std::uint32_t(t));
    c.gpsNext = (c.gpsNext + 1) & 3;
    c.gpsLast = c.gpsNext;
    c.gpsDiffs[c.gpsLast] = 0;
    c.gpsExtreme[c.gpsLast] = 0;
  }
  static void encodeGps(Encoder& e, Context& c, std::int64_t t) {
    for (;;) {
      const unsigned s = c.gpsLast;
      const std::int64_t d64 = std::int64_t(std::uint64_t(t) - std::uint64_t(c.gpsTimes[s]));
      const auto d32 = std::int32_t(d64);
      const bool fits = d64 == d32;
      if (c.gpsDiffs[s] == 0) {
        if (fits) {
          e.symbol(c.gpsNoDiff, 0);
          c.gps.code(e, 0, d32, 0);
          c.gpsDiffs[s] = d32;
          c.gpsExtreme[s] = 0;
        } else if (const unsigned i = otherSequence(c, t)) {
          e.symbol(c.gpsNoDiff, i + 1);
          c.gpsLast = (s + i) & 3;
          continue;
        } else {
          e.symbol(c.gpsNoDiff, 1);
          encodeFull(e, c, t);
        }
        c.gpsTimes[c.gpsLast] = t;
        return;
      }
      if (fits) {
        const float ratio = std::clamp(float(d32) / float(c.gpsDiffs[s]), -1e6f, 1e6f);
        const std::int32_t multi =
            ratio >= 0 ? std::int32_t(ratio + 0.5f) : std::int32_t(ratio - 0.5f);
        if (multi == 1) {
          e.symbol(c.gpsMulti, 1);
          c.gps.code(e, c.gpsDiffs[s], d32, 1);
          c.gpsExtreme[s] = 0;
        } else if (multi > 0) {
          if (multi < kMulti) {
            e.symbol(c.gpsMulti, std::uint32_t(multi));
            c.gps.code(e, wrapMul(multi, c.gpsDiffs[s]), d32, multi < 10 ? 2 : 3);
          } else {
            e.symbol(c.gpsMulti, kMulti);
            c.gps.code(e, wrapMul(kMulti, c.gpsDiffs[s]), d32, 4);
            countExtreme(c, d32);
          }
        } else if (multi < 0) {
          if (multi > kMultiMinus) {
            e.symbol(c.gpsMulti, std::uint32_t(kMulti - multi));
            c.gps.code(e, wrapMul(multi, c.gpsDiffs[s]), d32, 5);
          } else {
            e.symbol(c.gpsMulti, std::uint32_t(kMulti - kMultiMinus));
            c.gps.code(e, wrapMul(kMultiMinus, c.gpsDiffs[s]), d32, 6);
            countExtreme(c, d32);
          }
        } else {
          e.symbol(c.gpsMulti, 0);
          c.gps.code(e, 0, d32, 7);
          countExtreme(c, d32);
        }
      } else if (const unsigned i = otherSequence(c, t)) {
        e.symbol(c.gpsMulti, std::uint32_t(kMultiCodeFull) + i);
        c.gpsLast = (s + i) & 3;
        continue;
      } else {
        e.symbol(c.gpsMulti, kMultiCodeFull);
        encodeFull(e, c, t);
      }
      c.gpsTimes[c.gpsLast] = t;
      return;
    }
  }

  std::unique_ptr<std::array<Context, 4>> contexts_;
  int current_ = 0;
};

// RGB14 / RGBNIR14 / BYTE14: per-channel models and previous values; the previous value
// follows the channel only when a new channel is first seen (as LASzip does).
class Rgb14Codec {
 public:
  explicit Rgb14Codec(bool nir) : nir_(nir) {}
  int layers() const { return nir_ ? 2 : 1; }
  std::array<std::uint32_t, 2> layerSizes{};
  std::array<bool, 2> present{};
  std::array<Decoder, 2> dec;
  std::array<std::vector<std::uint8_t>, 2> encoded;

  void init(const std::uint8_t* first, int context) {
    for (auto& u : used_) u = false;
    used_[context] = true;
    lastContext_ = context;
    models_[context] = Rgb12V2Models();
    nirModels_[context] = NirModels();
    last_[context] = Rgb::load(first);
    lastNir_[context] = nir_ ? get<std::uint16_t>(first + 6) : 0;
  }
  // The previous value is the last context's, or a copy of it in a channel seen first.
  void switchTo(int context) {
    const int from = lastContext_;
    lastIndex_ = from;
    if (context != from) {
      lastContext_ = context;
      if (!used_[context]) {
        used_[context] = true;
        models_[context] = Rgb12V2Models();
        nirModels_[context] = NirModels();
        last_[context] = last_[from];
        lastNir_[context] = lastNir_[from];
        lastIndex_ = context;
      }
    }
  }
  void decode(std::uint8_t* item, int context) {
    switchTo(context);
    Rgb& last = last_[lastIndex_];
    if (present[0]) last = decodeRgb12V2(dec[0], models_[lastContext_], last);
    last.store(item);
    if (nir_) {
      std::uint16_t& v = lastNir_[lastIndex_];
      if (present[1]) {
        NirModels& m = nirModels_[lastContext_];
        const std::uint32_t sym = dec[1].symbol(m.used);
        std::uint32_t lo = v & 0xFF, hi = v >> 8;
        if (sym & 1) lo = (dec[1].symbol(m.low) + lo) & 0xFF;
        if (sym & 2) hi = (dec[1].symbol(m.high) + hi) & 0xFF;
        v = std::uint16_t(lo | (hi << 8));
      }
      put(item + 6, v);
    }
  }
  void encode(Encoder* enc, const std::uint8_t* item, int context) {
    switchTo(context);
    Rgb& last = last_[lastIndex_];
    const Rgb cur = Rgb::load(item);
    encodeRgb12V2(enc[0], models_[lastContext_], cur, last);
    present[0] = present[0] || cur.r != last.r || cur.g != last.g || cur.b != last.b;
    last = cur;
    if (nir_) {
      std::uint16_t& v = lastNir_[lastIndex_];
      const std::uint16_t n = get<std::uint16_t>(item + 6);
      NirModels& m = nirModels_[lastContext_];
      const std::uint32_t sym = std::uint32_t((n & 0xFF) != (v & 0xFF)) |
                                (std::uint32_t((n & 0xFF00) != (v & 0xFF00)) << 1);
      enc[1].symbol(m.used, sym);
      if (sym & 1) enc[1].symbol(m.low, std::uint8_t((n & 0xFF) - (v & 0xFF)));
      if (sym & 2) enc[1].symbol(m.high, std::uint8_t((n >> 8) - (v >> 8)));
      present[1] = present[1] || sym != 0;
      v = n;
    }
  }

 private:
  struct NirModels {
    SymbolModel used{4}, low{256}, high{256};
  };
  bool nir_;
  std::array<bool, 4> used_{};
  int lastContext_ = 0, lastIndex_ = 0;
  std::array<Rgb12V2Models, 4> models_;
  std::array<NirModels, 4> nirModels_;
  std::array<Rgb, 4> last_{};
  std::array<std::uint16_t, 4> lastNir_{};

 public:
  void resetIndex(int context) { lastIndex_ = context; }
};

class Byte14Codec {
 public:
  explicit Byte14Codec(int count)
      : n_(std::size_t(count)), layerSizes(n_), present(n_), dec(n_), encoded(n_) {
    for (auto& l : last_) l.assign(n_, 0);
  }
  std::size_t n_;
  std::vector<std::uint32_t> layerSizes;
  std::vector<char> present;
  std::vector<Decoder> dec;
  std::vector<std::vector<std::uint8_t>> encoded;

  void init(const std::uint8_t* first, int context) {
    for (auto& u : used_) u = false;
    used_[context] = true;
    lastContext_ = lastIndex_ = context;
    startModels(context);
    std::memcpy(last_[context].data(), first, n_);
  }
  void switchTo(int context) {
    const int from = lastContext_;
    lastIndex_ = from;
    if (context != from) {
      lastContext_ = context;
      if (!used_[context]) {
        used_[context] = true;
        startModels(context);
        last_[context] = last_[from];
        lastIndex_ = context;
      }
    }
  }
  void decode(std::uint8_t* item, int context) {
    switchTo(context);
    std::vector<std::uint8_t>& last = last_[lastIndex_];
    for (std::size_t i = 0; i < n_; ++i)
      if (present[i]) last[i] = std::uint8_t(last[i] + dec[i].symbol(models_[lastContext_][i]));
    std::memcpy(item, last.data(), n_);
  }
  void encode(Encoder* enc, const std::uint8_t* item, int context) {
    switchTo(context);
    std::vector<std::uint8_t>& last = last_[lastIndex_];
    for (std::size_t i = 0; i < n_; ++i) {
      const std::uint8_t diff = std::uint8_t(item[i] - last[i]);
      enc[i].symbol(models_[lastContext_][i], diff);
      if (diff) present[i] = 1;
      last[i] = item[i];
    }
  }

 private:
  void startModels(int context) { models_[context].assign(n_, SymbolModel(256)); }
  std::array<bool, 4> used_{};
  int lastContext_ = 0, lastIndex_ = 0;
  std::array<std::vector<SymbolModel>, 4> models_;
  std::array<std::vector<std::uint8_t>, 4> last_;
};

class LayeredCodec {
 public:
  explicit LayeredCodec(const std::vector<LaszipItem>& items) {
    int offset = 0;
    for (const LaszipItem& it : items) {
      if (it.type == kPoint14) pointOffset_ = offset;
      if (it.type == kRgb14 || it.type == kRgbNir14) {
        rgb_ = std::make_unique<Rgb14Codec>(it.type == kRgbNir14);
        rgbOffset_ = offset;
      }
      if (it.type == kByte14) {
        bytes_ = std::make_unique<Byte14Codec>(it.size);
        bytesOffset_ = offset;
      }
      offset += it.size;
    }
  }

  std::size_t decode(const std::uint8_t* data, std::size_t size, std::size_t count,
                     std::uint8_t* out, std::size_t rl) {
    std::size_t at = 0;
    auto need = [&](std::size_t bytes, const char* what) {
      if (size - at < bytes)
        throw StreamError(std::string("compressed data ends inside the chunk's ") + what);
    };
    need(rl + 4, "first point and point count");
    std::memcpy(out, data, rl);
    at = rl;
    const std::uint32_t stored = get<std::uint32_t>(data + at);
    at += 4;
    if (stored != count)
      throw StreamError("the chunk holds " + std::to_string(stored) +
                        " points, the chunk table says " + std::to_string(count));
    std::vector<std::uint32_t*> sizes;
    for (auto& s : point_.layerSizes) sizes.push_back(&s);
    if (rgb_)
      for (int i = 0; i < rgb_->layers(); ++i) sizes.push_back(&rgb_->layerSizes[std::size_t(i)]);
    if (bytes_)
      for (auto& s : bytes_->layerSizes) sizes.push_back(&s);
    need(4 * sizes.size(), "layer sizes");
    for (auto* s : sizes) {
      *s = get<std::uint32_t>(data + at);
      at += 4;
    }
    auto open = [&](Decoder& d, std::uint32_t bytes) -> bool {
      need(bytes, "layers (a layer size passes the chunk's end)");
      if (bytes) d.init(data + at, bytes);
      at += bytes;
      return bytes != 0;
    };
    for (int l = 0; l < kLayers14; ++l)
      point_.present[l] = open(point_.dec[l], point_.layerSizes[l]);
    if (rgb_)
      for (int i = 0; i < rgb_->layers(); ++i)
        rgb_->present[std::size_t(i)] =
            open(rgb_->dec[std::size_t(i)], rgb_->layerSizes[std::size_t(i)]);
    if (bytes_)
      for (std::size_t i = 0; i < bytes_->n_; ++i)
        bytes_->present[i] = open(bytes_->dec[i], bytes_->layerSizes[i]);
    if (!point_.present[kXy] && count > 1)
      throw StreamError("the chunk's coordinate layer is empty");
    int context = point_.init(out + pointOffset_);
    if (rgb_) {
      rgb_->init(out + rgbOffset_, context);
      rgb_->resetIndex(context);
    }
    if (bytes_) bytes_->init(out + bytesOffset_, context);
    for (std::size_t p = 1; p < count; ++p) {
      std::uint8_t* rec = out + p * rl;
      context = point_.decode(rec + pointOffset_);
      if (rgb_) rgb_->decode(rec + rgbOffset_, context);
      if (bytes_) bytes_->decode(rec + bytesOffset_, context);
    }
    return at;
  }

  void encode(const std::uint8_t* records, std::size_t count, std::size_t rl,
              std::vector<std::uint8_t>& out) {
    out.insert(out.end(), records, records + rl);
    const std::uint32_t n32 = std::uint32_t(count);
    out.insert(out.end(), reinterpret_cast<const std::uint8_t*>(&n32),
               reinterpret_cast<const std::uint8_t*>(&n32) + 4);
    std::vector<Encoder> pe, re, be;
    for (auto& v : point_.encoded) v.clear();
    for (int l = 0; l < kLayers14; ++l) {
      pe.emplace_back(&point_.encoded[l]);
      point_.present[l] = l == kXy;
    }
    int context = point_.init(records + pointOffset_);
    if (rgb_) {
      for (int i = 0; i < rgb_->layers(); ++i) {
        rgb_->encoded[std::size_t(i)].clear();
        re.emplace_back(&rgb_->encoded[std::size_t(i)]);
        rgb_->present[std::size_t(i)] = false;
      }
      rgb_->init(records + rgbOffset_, context);
      rgb_->resetIndex(context);
    }
    if (bytes_) {
      for (std::size_t i = 0; i < bytes_->n_; ++i) {
        bytes_->encoded[i].clear();
        be.emplace_back(&bytes_->encoded[i]);
        bytes_->present[i] = 0;
      }
      bytes_->init(records + bytesOffset_, context);
    }
    for (std::size_t p = 1; p < count; ++p) {
      const std::uint8_t* rec = records + p * rl;
      context = point_.encode(pe.data(), rec + pointOffset_);
      if (rgb_) rgb_->encode(re.data(), rec + rgbOffset_, context);
      if (bytes_) bytes_->encode(be.data(), rec + bytesOffset_, context);
    }
    std::vector<const std::vector<std::uint8_t>*> layers;
    auto finish = [&](Encoder& e, std::vector<std::uint8_t>& bytes, bool keep) {
      if (keep) {
        e.done();
      } else {
        bytes.clear();  // a field that never changed: an empty layer
      }
      const std::uint32_t size = std::uint32_t(bytes.size());
      out.insert(out.end(), reinterpret_cast<const std::uint8_t*>(&size),
                 reinterpret_cast<const std::uint8_t*>(&size) + 4);
      layers.push_back(&bytes);
    };
    for (int l = 0; l < kLayers14; ++l)
      finish(pe[std::size_t(l)], point_.encoded[l], point_.present[l] && count > 1);
    if (rgb_)
      for (int i = 0; i < rgb_->layers(); ++i)
        finish(re[std::size_t(i)], rgb_->encoded[std::size_t(i)], rgb_->present[std::size_t(i)]);
    if (bytes_)
      for (std::size_t i = 0; i < bytes_->n_; ++i)
        finish(be[i], bytes_->encoded[i], bytes_->present[i]);
    for (const auto* l : layers) out.insert(out.end(), l->begin(), l->end());
  }

 private:
  Point14Codec point_;
  std::unique_ptr<Rgb14Codec> rgb_;
  std::unique_ptr<Byte14Codec> bytes_;
  int pointOffset_ = 0, rgbOffset_ = 0, bytesOffset_ = 0;
};

}  // namespace lisar::laz
