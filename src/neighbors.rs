//! Neighbour lists (placeholder).
