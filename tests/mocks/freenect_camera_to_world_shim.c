/* Debian's fakenect build of libfreenect lacks freenect_camera_to_world, which libfreenect_sync links
 * against (nothing in the camera service calls it): this one-function stand-in, LD_PRELOADed, makes the
 * real binding load. Built by tests/mocks/fakenect.py. */
void freenect_camera_to_world(void *d, int x, int y, int z, double *wx, double *wy) { (void)d; (void)x; (void)y; (void)z; *wx = 0; *wy = 0; }
