// drummix::Arena, the block allocator behind the fused contacts' and the States' blocks: objects
// side by side in allocation order, each aligned as asked, blocks of 2 MiB on 2 MiB boundaries
// (what a huge page needs), a request larger than a block in a block of its own, and objects
// alive through their shared_ptr after the last handle on the arena itself is gone.
#include "common/Arena.hpp"
#include <gtest/gtest.h>
#include <boost/smart_ptr/make_shared.hpp>
#include <cstdint>

namespace {
using drummix::Arena;
using drummix::ArenaAllocator;

std::uintptr_t address(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }

struct Payload {
	double values[5]; // 40 bytes, 8-aligned: consecutive copies sit exactly 40 bytes apart
};
} // namespace

TEST(Arena, ObjectsSideBySideInOrderAndAligned)
{
	Arena a;
	char* first = static_cast<char*>(a.take(40, 8));
	EXPECT_EQ(address(first) % Arena::blockBytes, 0u); // a new block starts on a 2 MiB boundary
	char* second = static_cast<char*>(a.take(40, 8));
	EXPECT_EQ(second - first, 40);
	char* odd = static_cast<char*>(a.take(3, 1));
	EXPECT_EQ(odd - first, 80);
	char* aligned = static_cast<char*>(a.take(16, 64)); // rounded up from 83 to the next multiple of 64
	EXPECT_EQ(aligned - first, 128);
	EXPECT_TRUE(a.owns(first) && a.owns(aligned + 15));
	int outside = 0;
	EXPECT_FALSE(a.owns(&outside));
}

TEST(Arena, NewBlockWhenFullAndOversizeRequests)
{
	Arena a;
	char* first = static_cast<char*>(a.take(Arena::blockBytes - 8, 8));
	char* next  = static_cast<char*>(a.take(16, 8)); // does not fit the 8 bytes left: a new block
	EXPECT_EQ(address(next) % Arena::blockBytes, 0u);
	EXPECT_NE(next, first + Arena::blockBytes - 8);
	char* big = static_cast<char*>(a.take(3 * Arena::blockBytes + 1, 8)); // 4 blocks' worth, one allocation
	EXPECT_EQ(address(big) % Arena::blockBytes, 0u);
	EXPECT_TRUE(a.owns(first) && a.owns(next) && a.owns(big) && a.owns(big + 3 * Arena::blockBytes));
}

TEST(Arena, SharedObjectsKeepTheArenaAlive)
{
	boost::shared_ptr<Payload> kept;
	std::weak_ptr<Arena>       watch;
	{
		auto arena = std::make_shared<Arena>();
		auto p     = boost::allocate_shared<Payload>(ArenaAllocator<Payload>(arena));
		auto q     = boost::allocate_shared<Payload>(ArenaAllocator<Payload>(arena));
		EXPECT_TRUE(arena->owns(p.get()) && arena->owns(q.get()));
		// The control block lives in the arena with its object: copies made in order follow each other.
		EXPECT_GT(address(q.get()), address(p.get()));
		p->values[4] = 2.5;
		kept         = p;
		watch        = arena;
	}
	ASSERT_FALSE(watch.expired()); // the arena is gone only with its last object
	EXPECT_EQ(kept->values[4], 2.5);
	kept.reset();
	EXPECT_TRUE(watch.expired());
}
