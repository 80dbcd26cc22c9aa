//! Bounding-volume hierarchy for ray casts (being written).
