//! FGIL sim
