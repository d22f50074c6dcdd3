//! Integration tests of the whole engine, linked once into one binary.

mod cases;
