# tests of module integrate
