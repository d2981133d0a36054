// Handing freed memory back to the system between the stages of a run.
#pragma once

namespace granwave {

// Returns the heap's free pages to the system (glibc keeps them, so a process's resident size
// would not fall when a large object goes, and the next stage would run beside the last one's
// freed memory: a study's DEM run after a 256 x 960 frequency-domain solve held its ~600 MB).
// A no-op without glibc.
void release_free_memory();

}  // namespace granwave
