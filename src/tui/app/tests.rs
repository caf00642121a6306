//! Tests of the app state machine.
use super::*;
