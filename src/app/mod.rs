//! The interactive app (feature `gui`): panels read the analysis data structs only.
