"""The workflows as plain synchronous code: each takes a cancel event and a progress callback
and journals every measurement before reporting it."""
