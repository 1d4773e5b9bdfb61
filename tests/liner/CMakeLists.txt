# tests of module liner
