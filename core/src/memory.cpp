#include "granwave/core/memory.hpp"

#include <cstdlib>  // before the test below: a libc header is what defines __GLIBC__
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace granwave {

void release_free_memory() {
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

}  // namespace granwave
