# tests of module output
