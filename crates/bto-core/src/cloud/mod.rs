//! Point clouds: readers, writers, local frame, filters and density analysis.
