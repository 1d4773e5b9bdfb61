# tests of module geometry
