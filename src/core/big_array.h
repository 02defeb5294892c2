#pragma once
/// Filling large arrays (the BVH arrays a .clrt file or a build fills: up to hundreds of MB) at
/// memory speed: no zero-fill pass before the copy, and transparent huge pages where the kernel
/// offers them (madvise mode), so that first touch faults once per 2 MB, not per 4 KB.
#include <sys/mman.h>

#include <cstdint>
#include <cstring>
#include <iterator>
#include <type_traits>
#include <vector>

namespace clrt {

/// Asks for huge pages over [data, data + bytes) (the whole 2 MB pages inside it), memory
/// allocated but not yet touched; a hint only, and only for 4 MB or more (smaller ranges are not
/// worth a call).
inline void hint_huge_pages(void* data, size_t bytes) {
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  if (bytes < 2 * kHuge) return;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) & ~(kHuge - 1);
#ifdef MADV_HUGEPAGE
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

/// The same over v's allocated capacity.
template <typename T>
void hint_huge_pages(std::vector<T>& v) {
  hint_huge_pages(v.data(), v.capacity() * sizeof(T));
}

/// A random-access iterator over T records at any byte alignment (a mapped file's sections),
/// each read with memcpy: std::vector::insert then constructs each element once, in place.
template <typename T>
class UnalignedRecords {
  static_assert(std::is_trivially_copyable<T>::value, "records are copied as bytes");

 public:
  using iterator_category = std::random_access_iterator_tag;
  using value_type = T;
  using difference_type = std::ptrdiff_t;
  using pointer = const T*;
  using reference = T;
  explicit UnalignedRecords(const char* p) : p_(p) {}
  T operator*() const {
    T t;
    std::memcpy(&t, p_, sizeof(T));
    return t;
  }
  T operator[](difference_type i) const { return *(*this + i); }
  UnalignedRecords& operator++() { return p_ += sizeof(T), *this; }
  UnalignedRecords operator++(int) { UnalignedRecords c = *this; return ++*this, c; }
  UnalignedRecords& operator--() { return p_ -= sizeof(T), *this; }
  UnalignedRecords& operator+=(difference_type n) { return p_ += n * difference_type(sizeof(T)), *this; }
  UnalignedRecords operator+(difference_type n) const { return UnalignedRecords(p_ + n * difference_type(sizeof(T))); }
  difference_type operator-(const UnalignedRecords& o) const { return (p_ - o.p_) / difference_type(sizeof(T)); }
  bool operator==(const UnalignedRecords& o) const { return p_ == o.p_; }
  bool operator!=(const UnalignedRecords& o) const { return p_ != o.p_; }
  bool operator<(const UnalignedRecords& o) const { return p_ < o.p_; }

 private:
  const char* p_;
};

/// `count` T records from `bytes` (any alignment) as a new array: one write of each byte.
template <typename T>
std::vector<T> records_from_bytes(const char* bytes, size_t count) {
  std::vector<T> v;
  v.reserve(count);
  hint_huge_pages(v);
  v.insert(v.end(), UnalignedRecords<T>(bytes), UnalignedRecords<T>(bytes + count * sizeof(T)));
  return v;
}

}  // namespace clrt
