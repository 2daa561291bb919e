// Open-addressing hash containers for 64-bit integer keys (lattice keys). Flat arrays,
// linear probing, power-of-two capacity: the core's lattice lookups are hot, and the standard
// node-based containers cost an allocation per entry.
#pragma once

#include <cstdint>
#include <vector>

namespace hexmesh::detail {

inline std::uint64_t MixKey(std::uint64_t k) {
  // splitmix64 finalizer (Steele, Lea, Flood 2014): cheap and well spread for packed keys.
  k ^= k >> 30;
  k *= 0xbf58476d1ce4e5b9ULL;
  k ^= k >> 27;
  k *= 0x94d049bb133111ebULL;
  k ^= k >> 31;
  return k;
}

// Map from uint64 key to uint32 value. Key ~0 is reserved. Key and value share a slot so a
// probe touches one cache line.
class FlatKeyMap {
 public:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  explicit FlatKeyMap(std::size_t expected = 16) { Rehash(CapacityFor(expected)); }

  std::size_t size() const { return size_; }

  // Returns the value for key, inserting `value` first when absent. `inserted` tells which.
  std::uint32_t FindOrInsert(std::uint64_t key, std::uint32_t value, bool* inserted) {
    if ((size_ + 1) * 4 > slots_.size() * 3) Rehash(slots_.size() * 2);
    std::size_t i = MixKey(key) & mask_;
    while (true) {
      Slot& s = slots_[i];
      if (s.key == key) {
        *inserted = false;
        return s.value;
      }
      if (s.key == kEmpty) {
        s.key = key;
        s.value = value;
        ++size_;
        *inserted = true;
        return value;
      }
      i = (i + 1) & mask_;
    }
  }

  // Hints the CPU to fetch key's home slot: issuing several before the lookups lets their
  // cache misses overlap.
  void Prefetch(std::uint64_t key) const { __builtin_prefetch(&slots_[MixKey(key) & mask_]); }

  // Returns true and sets *value when key is present.
  bool Find(std::uint64_t key, std::uint32_t* value) const {
    std::size_t i = MixKey(key) & mask_;
    while (true) {
      const Slot& s = slots_[i];
      if (s.key == key) {
        *value = s.value;
        return true;
      }
      if (s.key == kEmpty) return false;
      i = (i + 1) & mask_;
    }
  }

 private:
  struct Slot {
    std::uint64_t key;
    std::uint32_t value;
  };
  static std::size_t CapacityFor(std::size_t n) {
    std::size_t cap = 16;
    while (cap * 3 < n * 4 + 4) cap *= 2;
    return cap;
  }
  void Rehash(std::size_t capacity) {
    std::vector<Slot> old = std::move(slots_);
    slots_.assign(capacity, Slot{kEmpty, 0});
    mask_ = capacity - 1;
    size_ = 0;
    for (const Slot& s : old) {
      if (s.key == kEmpty) continue;
      std::size_t j = MixKey(s.key) & mask_;
      while (slots_[j].key != kEmpty) j = (j + 1) & mask_;
      slots_[j] = s;
      ++size_;
    }
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

// Set of uint64 keys. Key ~0 is reserved.
class FlatKeySet {
 public:
  explicit FlatKeySet(std::size_t expected = 16) : map_(expected) {}
  bool Insert(std::uint64_t key) {
    bool inserted = false;
    map_.FindOrInsert(key, 0, &inserted);
    return inserted;
  }
  bool Contains(std::uint64_t key) const {
    std::uint32_t v;
    return map_.Find(key, &v);
  }
  std::size_t size() const { return map_.size(); }

 private:
  FlatKeyMap map_;
};

}  // namespace hexmesh::detail
