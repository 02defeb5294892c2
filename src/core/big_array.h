#pragma once
/// Filling large arrays (the BVH arrays a .clrt file or a build fills: up to hundreds of MB) at
/// memory speed: no zero-fill pass before the copy, and transparent huge pages where the kernel
/// offers them (madvise mode), so that first touch faults once per 2 MB, not per 4 KB.
#include <sys/mman.h>

#include <cstdint>
#include <cstring>
#include <iterator>
#include <new>
#include <type_traits>
#include <vector>

namespace clrt {

/// Prepares [data, data + bytes), memory allocated but not yet touched, to be filled: huge pages
/// over the whole 2 MB pages inside it (4 MB or more), then its pages faulted in by one call
/// (MADV_POPULATE_WRITE, Linux 5.14) rather than one trap per 4 KB page at first touch, which
/// a virtual machine pays dearly for. Hints only: an older kernel ignores them.
inline void hint_huge_pages(void* data, size_t bytes) {
  constexpr uintptr_t kHuge = uintptr_t(2) << 20, kPage = 4096;
  const uintptr_t at = reinterpret_cast<uintptr_t>(data);
#ifdef MADV_HUGEPAGE
  const uintptr_t begin = (at + kHuge - 1) & ~(kHuge - 1), end = (at + bytes) & ~(kHuge - 1);
  if (bytes >= 2 * kHuge && end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
#ifdef MADV_POPULATE_WRITE
  const uintptr_t first = (at + kPage - 1) & ~(kPage - 1), last = (at + bytes) & ~(kPage - 1);
  if (bytes >= 16 * kPage && last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_POPULATE_WRITE);
#endif
}

/// The same over v's allocated capacity.
template <typename T, typename A>
void hint_huge_pages(std::vector<T, A>& v) {
  hint_huge_pages(v.data(), v.capacity() * sizeof(T));
}

/// Room for n elements in v, for an array about to be filled: a new block (none when v has the
/// room) is prepared by hint_huge_pages. The per-instance arrays of a scene of 10,000s of
/// instances (a few MB each) take it: this virtual machine pays about 5 us a 4 KB page at first
/// touch, in one fault each.
template <typename T, typename A>
void reserve_to_fill(std::vector<T, A>& v, size_t n) {
  if (n <= v.capacity()) return;
  v.reserve(n);
  hint_huge_pages(v);
}

/// The allocator of the BVH arrays (BigVector). A request of 2 MB or more gets whole 2 MB pages
/// of its own, mapped at a 2 MB boundary and advised as transparent huge pages (MADV_HUGEPAGE):
/// then filling the array faults once per 2 MB, and walking it misses the TLB once per 2 MB,
/// not per 4 KB, which on a virtual machine (nested page walks) is dear. malloc's own large
/// blocks start 16 bytes past a page, so an array under 4 MB held no whole 2 MB page at all.
/// Smaller requests, and every request under AddressSanitizer (which must see each block),
/// come from operator new. Elements are constructed as std::allocator constructs them.
template <typename T, size_t kMinBytes = size_t(2) << 20>
class BigAllocator {
 public:
  using value_type = T;
  template <typename U>
  struct rebind {
    using other = BigAllocator<U, kMinBytes>;
  };
  BigAllocator() noexcept = default;
  template <typename U>
  BigAllocator(const BigAllocator<U, kMinBytes>&) noexcept {}
  T* allocate(size_t n) {
    if (n > size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    const size_t bytes = n * sizeof(T);
    if (!maps(bytes)) return static_cast<T*>(::operator new(bytes, std::align_val_t(alignof(T))));
    const size_t len = round_up(bytes);
    void* m = ::mmap(nullptr, len + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) throw std::bad_alloc();
    char* base = static_cast<char*>(m);
    char* at = reinterpret_cast<char*>((reinterpret_cast<uintptr_t>(base) + kHuge - 1) & ~(kHuge - 1));
    if (at > base) ::munmap(base, size_t(at - base));
    if (base + kHuge > at) ::munmap(at + len, size_t(base + kHuge - at));
#ifdef MADV_HUGEPAGE
    ::madvise(at, len, MADV_HUGEPAGE);
#endif
    return reinterpret_cast<T*>(at);
  }
  void deallocate(T* p, size_t n) noexcept {
    const size_t bytes = n * sizeof(T);
    if (maps(bytes))
      ::munmap(p, round_up(bytes));
    else
      ::operator delete(p, std::align_val_t(alignof(T)));
  }
  /// True when a block of this many bytes gets pages of its own (never under AddressSanitizer).
  static bool maps(size_t bytes) { return !kSanitized && bytes >= kMinBytes; }
  template <typename U>
  bool operator==(const BigAllocator<U, kMinBytes>&) const noexcept { return true; }
  template <typename U>
  bool operator!=(const BigAllocator<U, kMinBytes>&) const noexcept { return false; }

 private:
  static constexpr size_t kHuge = size_t(2) << 20;
#if defined(__SANITIZE_ADDRESS__)
  static constexpr bool kSanitized = true;
#elif defined(__has_feature)
  static constexpr bool kSanitized = __has_feature(address_sanitizer);
#else
  static constexpr bool kSanitized = false;
#endif
  static size_t round_up(size_t bytes) { return (bytes + kHuge - 1) & ~(kHuge - 1); }
};

/// A vector of BVH records (nodes, triangles, packets) in BigAllocator's memory.
template <typename T>
using BigVector = std::vector<T, BigAllocator<T>>;

/// A per-instance array (instances, their matrices and records): blocks of 512 KB or more on
/// 2 MB pages of their own. A scene of 10,000 instances fills a dozen such arrays of 0.2 to
/// 2.6 MB when it is loaded and at each frame, and this virtual machine pays about 4 us for the
/// first touch of each 4 KB page even when it was populated; a block's unused rest of its last
/// 2 MB is never touched.
template <typename T>
using InstanceVector = std::vector<T, BigAllocator<T, size_t(512) << 10>>;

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

/// Appends `count` T records from `bytes` (any alignment) to v: one write of each byte.
template <typename T, typename A>
void append_records(std::vector<T, A>& v, const char* bytes, size_t count) {
  v.insert(v.end(), UnalignedRecords<T>(bytes), UnalignedRecords<T>(bytes + count * sizeof(T)));
}

/// `count` T records from `bytes` (any alignment) as a new array.
template <typename T, typename A = std::allocator<T>>
std::vector<T, A> records_from_bytes(const char* bytes, size_t count) {
  std::vector<T, A> v;
  reserve_to_fill(v, count);
  append_records(v, bytes, count);
  return v;
}

}  // namespace clrt
