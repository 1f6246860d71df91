// A core source.
