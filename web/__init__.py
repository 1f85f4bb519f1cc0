"""Web front ends: the viser 3D studio and the static tablet pages (they arrive with the
server and studio work; each scene part takes its viser server explicitly)."""
