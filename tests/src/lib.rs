//! Shared helpers for ergoscan's integration tests.
