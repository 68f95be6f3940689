#pragma once
// Private: the arithmetic coder of the LAZ format (LASzip compressed-data specification): the
// adaptive symbol and bit models, the range decoder and encoder, and the integer corrector
// coder that every item codec is built on. Decoder and encoder share the models, so one item
// codec written against `Coder` runs both ways (Decoder ignores the value it is given and
// returns the decoded one; Encoder codes the value and returns it).
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace lisar::laz {

// Raised when a compressed stream ends before its points do (a truncated chunk, a lying chunk
// table); the chunk reader adds the file and chunk to the message.
struct StreamError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline constexpr std::uint32_t kMaxLength = 0xFFFFFFFFu;  // initial interval length
inline constexpr std::uint32_t kMinLength = 0x01000000u;  // renormalise below this
inline constexpr int kSymbolLengthShift = 15;
inline constexpr std::uint32_t kSymbolMaxCount = 1u << kSymbolLengthShift;
inline constexpr int kBitLengthShift = 13;
inline constexpr std::uint32_t kBitMaxCount = 1u << kBitLengthShift;

// Adaptive model over `symbols` symbols; counts are rescaled periodically (the update cycle
// grows by 5/4 up to 8 * (symbols + 6)).
class SymbolModel {
 public:
  explicit SymbolModel(std::uint32_t symbols = 2) { init(symbols); }

  void init(std::uint32_t symbols) {
    if (symbols < 2 || symbols > (1u << 11)) throw std::logic_error("LAZ model: bad symbol count");
    symbols_ = symbols;
    lastSymbol_ = symbols - 1;
    if (symbols > 16) {
      int tableBits = 3;
      while (symbols > (1u << (tableBits + 2))) ++tableBits;
      tableSize_ = 1u << tableBits;
      tableShift_ = kSymbolLengthShift - tableBits;
      table_.assign(tableSize_ + 2, 0);
    } else {
      tableSize_ = tableShift_ = 0;
      table_.clear();
    }
    distribution_.assign(symbols, 0);
    count_.assign(symbols, 1);
    totalCount_ = 0;
    updateCycle_ = symbols;
    update();
    updateCycle_ = symbolsUntilUpdate_ = (symbols + 6) >> 1;
  }

  void update() {
    totalCount_ += updateCycle_;
    if (totalCount_ > kSymbolMaxCount) {  // halve the counts
      totalCount_ = 0;
      for (auto& c : count_) {
        c = (c + 1) >> 1;
        totalCount_ += c;
      }
    }
    std::uint32_t sum = 0, s = 0;
    const std::uint32_t scale = 0x80000000u / totalCount_;
    if (tableSize_ == 0) {
      for (std::uint32_t k = 0; k < symbols_; ++k) {
        distribution_[k] = (scale * sum) >> (31 - kSymbolLengthShift);
        sum += count_[k];
      }
    } else {
      for (std::uint32_t k = 0; k < symbols_; ++k) {
        distribution_[k] = (scale * sum) >> (31 - kSymbolLengthShift);
        sum += count_[k];
        const std::uint32_t w = distribution_[k] >> tableShift_;
        while (s < w) table_[++s] = k - 1;
      }
      table_[0] = 0;
      while (s <= tableSize_) table_[++s] = symbols_ - 1;
    }
    updateCycle_ = (5 * updateCycle_) >> 2;
    const std::uint32_t maxCycle = (symbols_ + 6) << 3;
    if (updateCycle_ > maxCycle) updateCycle_ = maxCycle;
    symbolsUntilUpdate_ = updateCycle_;
  }

  void count(std::uint32_t sym) {
    ++count_[sym];
    if (--symbolsUntilUpdate_ == 0) update();
  }

  std::uint32_t symbols_ = 0, lastSymbol_ = 0, tableSize_ = 0, tableShift_ = 0;
  std::uint32_t totalCount_ = 0, updateCycle_ = 0, symbolsUntilUpdate_ = 0;
  std::vector<std::uint32_t> distribution_, count_, table_;
};

class BitModel {
 public:
  void update() {
    bitCount_ += updateCycle_;
    if (bitCount_ > kBitMaxCount) {
      bitCount_ = (bitCount_ + 1) >> 1;
      bit0Count_ = (bit0Count_ + 1) >> 1;
      if (bit0Count_ == bitCount_) ++bitCount_;
    }
    const std::uint32_t scale = 0x80000000u / bitCount_;
    bit0Prob_ = (bit0Count_ * scale) >> (31 - kBitLengthShift);
    updateCycle_ = (5 * updateCycle_) >> 2;
    if (updateCycle_ > 64) updateCycle_ = 64;
    bitsUntilUpdate_ = updateCycle_;
  }
  std::uint32_t bit0Count_ = 1, bitCount_ = 2, bit0Prob_ = 1u << (kBitLengthShift - 1);
  std::uint32_t bitsUntilUpdate_ = 4, updateCycle_ = 4;
};

// Range decoder over one in-memory stream (a chunk, or one layer of a layered chunk).
class Decoder {
 public:
  static constexpr bool kEncode = false;

  // Starts decoding [data, data + size): reads the 4 initial bytes.
  void init(const std::uint8_t* data, std::size_t size) {
    at_ = data;
    end_ = data + size;
    length_ = kMaxLength;
    value_ = 0;
    for (int i = 0; i < 4; ++i) value_ = (value_ << 8) | nextByte();
  }
  // Bytes consumed so far (the chunk size once its last point is decoded).
  std::size_t consumed(const std::uint8_t* start) const { return std::size_t(at_ - start); }

  std::uint32_t bit(BitModel& m, std::uint32_t = 0) {
    const std::uint32_t x = m.bit0Prob_ * (length_ >> kBitLengthShift);
    std::uint32_t sym;
    if (value_ < x) {
      sym = 0;
      length_ = x;
      ++m.bit0Count_;
    } else {
      sym = 1;
      value_ -= x;
      length_ -= x;
    }
    if (length_ < kMinLength) renorm();
    if (--m.bitsUntilUpdate_ == 0) m.update();
    return sym;
  }

  std::uint32_t symbol(SymbolModel& m, std::uint32_t = 0) {
    std::uint32_t sym, x, y = length_;
    if (!m.table_.empty()) {
      length_ >>= kSymbolLengthShift;
      const std::uint32_t dv = value_ / length_;
      const std::uint32_t t = dv >> m.tableShift_;
      if (t > m.tableSize_) throw StreamError("corrupt compressed data (symbol out of range)");
      sym = m.table_[t];
      std::uint32_t n = m.table_[t + 1] + 1;
      while (n > sym + 1) {  // bisection within the table's bracket
        const std::uint32_t k = (sym + n) >> 1;
        if (m.distribution_[k] > dv)
          n = k;
        else
          sym = k;
      }
      x = m.distribution_[sym] * length_;
      if (sym != m.lastSymbol_) y = m.distribution_[sym + 1] * length_;
    } else {
      x = sym = 0;
      length_ >>= kSymbolLengthShift;
      std::uint32_t n = m.symbols_, k = n >> 1;
      do {
        const std::uint32_t z = length_ * m.distribution_[k];
        if (z > value_) {
          n = k;
          y = z;
        } else {
          sym = k;
          x = z;
        }
      } while ((k = (sym + n) >> 1) != sym);
    }
    value_ -= x;
    length_ = y - x;
    if (length_ < kMinLength) renorm();
    m.count(sym);
    return sym;
  }

  // Raw bits (1-32) without a model.
  std::uint32_t bits(int n, std::uint32_t = 0) {
    if (n > 19) {
      const std::uint32_t low = bits(16);
      return (bits(n - 16) << 16) | low;
    }
    length_ >>= n;
    const std::uint32_t sym = value_ / length_;
    value_ -= length_ * sym;
    if (length_ < kMinLength) renorm();
    if (sym >> n) throw StreamError("corrupt compressed data (raw bits out of range)");
    return sym;
  }
  std::uint32_t int32(std::uint32_t = 0) {
    const std::uint32_t low = bits(16);
    return (bits(16) << 16) | low;
  }
  std::uint64_t int64(std::uint64_t = 0) {
    const std::uint64_t low = int32();
    return (std::uint64_t(int32()) << 32) | low;
  }

 private:
  std::uint32_t nextByte() {
    if (at_ >= end_) throw StreamError("compressed data ends early");
    return *at_++;
  }
  void renorm() {
    do {
      value_ = (value_ << 8) | nextByte();
      length_ <<= 8;
    } while (length_ < kMinLength);
  }

  const std::uint8_t* at_ = nullptr;
  const std::uint8_t* end_ = nullptr;
  std::uint32_t value_ = 0, length_ = kMaxLength;
};

// Range encoder appending to a byte vector (carries propagate back into it).
class Encoder {
 public:
  static constexpr bool kEncode = true;

  explicit Encoder(std::vector<std::uint8_t>* out) : out_(out) {}

  std::uint32_t bit(BitModel& m, std::uint32_t sym) {
    const std::uint32_t x = m.bit0Prob_ * (length_ >> kBitLengthShift);
    if (sym == 0) {
      length_ = x;
      ++m.bit0Count_;
    } else {
      add(x);
      length_ -= x;
    }
    if (length_ < kMinLength) renorm();
    if (--m.bitsUntilUpdate_ == 0) m.update();
    return sym;
  }

  std::uint32_t symbol(SymbolModel& m, std::uint32_t sym) {
    if (sym == m.lastSymbol_) {
      const std::uint32_t x = m.distribution_[sym] * (length_ >> kSymbolLengthShift);
      add(x);
      length_ -= x;
    } else {
      length_ >>= kSymbolLengthShift;
      const std::uint32_t x = m.distribution_[sym] * length_;
      add(x);
      length_ = m.distribution_[sym + 1] * length_ - x;
    }
    if (length_ < kMinLength) renorm();
    m.count(sym);
    return sym;
  }

  std::uint32_t bits(int n, std::uint32_t sym) {
    const std::uint32_t value = sym;
    if (n > 19) {
      bits(16, sym & 0xFFFFu);
      sym >>= 16;
      n -= 16;
    }
    length_ >>= n;
    add(sym * length_);
    if (length_ < kMinLength) renorm();
    return value;
  }
  std::uint32_t int32(std::uint32_t v) {
    bits(16, v & 0xFFFFu);
    bits(16, v >> 16);
    return v;
  }
  std::uint64_t int64(std::uint64_t v) {
    int32(std::uint32_t(v));
    int32(std::uint32_t(v >> 32));
    return v;
  }

  // Flushes the interval: afterwards a decoder reading this stream ends exactly at its end.
  void done() {
    const std::uint32_t initBase = base_;
    bool anotherByte = true;
    if (length_ > 2 * kMinLength) {
      base_ += kMinLength;
      length_ = kMinLength >> 1;
    } else {
      base_ += kMinLength >> 1;
      length_ = kMinLength >> 9;
      anotherByte = false;
    }
    if (initBase > base_) carry();
    renorm();
    out_->push_back(0);
    out_->push_back(0);
    if (anotherByte) out_->push_back(0);
  }

 private:
  void add(std::uint32_t x) {
    const std::uint32_t initBase = base_;
    base_ += x;
    if (initBase > base_) carry();
  }
  void carry() {
    std::size_t i = out_->size() - start_;
    while (i > 0) {
      std::uint8_t& b = (*out_)[start_ + --i];
      if (b != 0xFF) {
        ++b;
        return;
      }
      b = 0;
    }
  }
  void renorm() {
    do {
      out_->push_back(std::uint8_t(base_ >> 24));
      base_ <<= 8;
      length_ <<= 8;
    } while (length_ < kMinLength);
  }

  std::vector<std::uint8_t>* out_;
  std::size_t start_ = out_->size();  // carries never reach bytes before this stream
  std::uint32_t base_ = 0, length_ = kMaxLength;
};

// The integer corrector coder: codes real - pred in the interval class k (its bit length)
// with one model per context, then the offset inside the class (the top bitsHigh bits
// modelled, the rest raw).
class IntegerCoder {
 public:
  IntegerCoder() = default;
  IntegerCoder(std::uint32_t bits, std::uint32_t contexts, std::uint32_t bitsHigh = 8,
               std::uint32_t range = 0) {
    init(bits, contexts, bitsHigh, range);
  }

  void init(std::uint32_t bits, std::uint32_t contexts, std::uint32_t bitsHigh = 8,
            std::uint32_t range = 0) {
    bitsHigh_ = bitsHigh;
    if (range) {
      corrBits_ = 0;
      corrRange_ = range;
      while (range) {
        range >>= 1;
        ++corrBits_;
      }
      if (corrRange_ == 1u << (corrBits_ - 1)) --corrBits_;
      corrMin_ = -std::int32_t(corrRange_ / 2);
      corrMax_ = corrMin_ + std::int32_t(corrRange_ - 1);
    } else if (bits && bits < 32) {
      corrBits_ = bits;
      corrRange_ = 1u << bits;
      corrMin_ = -std::int32_t(corrRange_ / 2);
      corrMax_ = corrMin_ + std::int32_t(corrRange_ - 1);
    } else {
      corrBits_ = 32;
      corrRange_ = 0;
      corrMin_ = INT32_MIN;
      corrMax_ = INT32_MAX;
    }
    bitsModels_.assign(contexts, SymbolModel(corrBits_ + 1));
    corrector0_ = BitModel();
    corrector_.clear();
    for (std::uint32_t i = 1; i <= corrBits_; ++i)
      corrector_.emplace_back(i <= bitsHigh_ ? 1u << i : 1u << bitsHigh_);
  }

  std::uint32_t k() const { return k_; }

  std::int32_t code(Decoder& dec, std::int32_t pred, std::int32_t /*real*/, std::uint32_t ctx) {
    std::int32_t c;
    k_ = dec.symbol(bitsModels_[ctx]);
    if (k_ != 0) {
      if (k_ < 32) {
        if (k_ <= bitsHigh_) {
          c = std::int32_t(dec.symbol(corrector_[k_ - 1]));
        } else {
          const int k1 = int(k_ - bitsHigh_);
          c = std::int32_t(dec.symbol(corrector_[k_ - 1]));
          c = std::int32_t((std::uint32_t(c) << k1) | dec.bits(k1));
        }
        if (c >= std::int32_t(1u << (k_ - 1)))
          c += 1;
        else
          c -= std::int32_t((1u << k_) - 1);
      } else {
        c = corrMin_;
      }
    } else {
      c = std::int32_t(dec.bit(corrector0_));
    }
    std::int32_t real = std::int32_t(std::uint32_t(pred) + std::uint32_t(c));
    if (real < 0)
      real = std::int32_t(std::uint32_t(real) + corrRange_);
    else if (corrRange_ && std::uint32_t(real) >= corrRange_)
      real = std::int32_t(std::uint32_t(real) - corrRange_);
    return real;
  }

  std::int32_t code(Encoder& enc, std::int32_t pred, std::int32_t real, std::uint32_t ctx) {
    std::int32_t c = std::int32_t(std::uint32_t(real) - std::uint32_t(pred));
    if (c < corrMin_)
      c = std::int32_t(std::uint32_t(c) + corrRange_);
    else if (c > corrMax_)
      c = std::int32_t(std::uint32_t(c) - corrRange_);
    std::uint32_t c1 = c <= 0 ? 0u - std::uint32_t(c) : std::uint32_t(c) - 1;
    k_ = 0;
    while (c1) {
      c1 >>= 1;
      ++k_;
    }
    enc.symbol(bitsModels_[ctx], k_);
    if (k_ != 0) {
      if (k_ < 32) {
        if (c >= 0)
          c -= 1;
        else
          c += std::int32_t((1u << k_) - 1);
        if (k_ <= bitsHigh_) {
          enc.symbol(corrector_[k_ - 1], std::uint32_t(c));
        } else {
          const int k1 = int(k_ - bitsHigh_);
          c1 = std::uint32_t(c) & ((1u << k1) - 1);
          enc.symbol(corrector_[k_ - 1], std::uint32_t(c) >> k1);
          enc.bits(k1, c1);
        }
      }
    } else {
      enc.bit(corrector0_, std::uint32_t(c));
    }
    return real;
  }

 private:
  std::uint32_t k_ = 0, bitsHigh_ = 8, corrBits_ = 0, corrRange_ = 0;
  std::int32_t corrMin_ = 0, corrMax_ = 0;
  std::vector<SymbolModel> bitsModels_;
  BitModel corrector0_;
  std::vector<SymbolModel> corrector_;
};

}  // namespace lisar::laz
