//! Readers and writers of meshes, point clouds and manifests (issue 2). Bytes in, data out.
