// Bump allocation for objects YADE holds by shared_ptr (contacts' geometry and physics, bodies'
// states) that the hot loops read in order: copies made side by side in that order, in blocks
// of 2 MiB aligned to 2 MiB and offered to the kernel as huge pages (transparent huge pages in
// "madvise" mode), so a pass over them streams through memory with a TLB entry a block instead
// of a miss per object. Nothing is freed until the last object allocated here is gone (each
// object's control block holds an allocator, which holds the arena).
#pragma once
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <new>
#include <utility>
#include <vector>
#include <sys/mman.h>

namespace drummix {

class Arena {
public:
	static constexpr size_t blockBytes = size_t(1) << 21;

	void* take(size_t bytes, size_t align)
	{
		size_t at = (used_ + align - 1) / align * align;
		if (blocks_.empty() || at + bytes > blocks_.back().second) {
			const size_t capacity = (bytes + blockBytes - 1) / blockBytes * blockBytes;
			void*        p        = std::aligned_alloc(blockBytes, capacity);
			if (!p) throw std::bad_alloc();
			// Advice only: without huge pages the block is still contiguous.
			(void)madvise(p, capacity, MADV_HUGEPAGE);
			blocks_.emplace_back(Block(static_cast<char*>(p)), capacity);
			at = 0;
		}
		used_ = at + bytes;
		return blocks_.back().first.get() + at;
	}
	bool owns(const void* p) const
	{
		const char* c = static_cast<const char*>(p);
		for (const auto& b : blocks_)
			if (c >= b.first.get() && c < b.first.get() + b.second) return true;
		return false;
	}

private:
	struct Free {
		void operator()(char* p) const noexcept { std::free(p); }
	};
	using Block = std::unique_ptr<char[], Free>;
	std::vector<std::pair<Block, size_t>> blocks_; // and their capacities
	size_t                                used_ = 0;
};

template <class T> struct ArenaAllocator {
	using value_type = T;
	std::shared_ptr<Arena> arena;
	explicit ArenaAllocator(std::shared_ptr<Arena> a)
	        : arena(std::move(a))
	{
	}
	template <class U>
	ArenaAllocator(const ArenaAllocator<U>& o)
	        : arena(o.arena)
	{
	}
	T*   allocate(size_t n) { return static_cast<T*>(arena->take(n * sizeof(T), alignof(T))); }
	void deallocate(T*, size_t) noexcept { } // with the arena
	template <class U> bool operator==(const ArenaAllocator<U>& o) const { return arena == o.arena; }
	template <class U> bool operator!=(const ArenaAllocator<U>& o) const { return arena != o.arena; }
};

} // namespace drummix
