"""The steps, one module each, as plain synchronous code: `run(job, ...)` on a `Job` (a cell, the
session it journals into, a cancel event, a progress callback, the technician). Every step
journals each measurement before reporting it and resumes where a stopped run left off.

orientation (orient) · tcp · frame · gather · repeatability · moved_board (test) · comparator ·
jog (one gated step, no session); export fits and writes profiles from what was gathered."""
