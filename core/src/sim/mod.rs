//! Scenarios, policies, studies and episodes of SPEC section 3.3 (issue 4).
