"""Files: session journals, profiles and points CSV. The profile reader is numpy-only."""
