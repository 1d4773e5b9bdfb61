# tests of module wear
