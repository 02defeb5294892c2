#pragma once
/// A read-only view of contiguous elements: a batch of rays where it lies (RaySpan), or what the
/// validators and statistics of a BVH read, so that they serve a BLAS's own arrays and its
/// slice of a world's flattened arrays alike.
#include <cstddef>
#include <vector>

namespace clrt {

template <typename T>
class Span {
 public:
  Span() = default;
  Span(const T* data, size_t size) : data_(data), size_(size) {}
  template <typename A>
  Span(const std::vector<T, A>& v) : data_(v.data()), size_(v.size()) {}  // NOLINT: implicit by design
  const T* data() const { return data_; }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const T& operator[](size_t i) const { return data_[i]; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }

 private:
  const T* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace clrt
