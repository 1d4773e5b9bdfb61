# tests of module sim
