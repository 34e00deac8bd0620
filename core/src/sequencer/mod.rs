//! Region graphs, chain designs, SLEM and sequences of SPEC section 2 (issue 3).

pub mod sdp;
