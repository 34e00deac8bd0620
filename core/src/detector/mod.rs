//! The anomaly detector of SPEC section 1 (issue 2).
