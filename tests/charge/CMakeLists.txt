# tests of module charge
