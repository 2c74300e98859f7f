/* A stand-in for the Kinova SDK's shared library (Kinova.API.USBCommandLayerUbuntu.so), built by
 * tests/mocks/kinova_stub.py. It has the SDK's function names, and its structs are transcribed from
 * KinovaTypes.h of the SDK 5.03 in C syntax, so a layout mistake on the Python side (a missing
 * Actuator7, an enum of the wrong size) shows up as wrong sizes or shifted values. It records calls
 * (stub_calls, in the order of the enum below: kinova_stub.CALL) and returns canned angles. */
#include <string.h>
enum POSITION_TYPE { NOMOVEMENT_POSITION = 0, ANGULAR_VELOCITY = 8 };
enum HAND_MODE { HAND_NOMOVEMENT, POSITION_MODE };
struct AngularInfo { float Actuator1, Actuator2, Actuator3, Actuator4, Actuator5, Actuator6, Actuator7; };
struct FingersPosition { float Finger1, Finger2, Finger3; };
struct AngularPosition { struct AngularInfo Actuators; struct FingersPosition Fingers; };
struct CartesianInfo { float X, Y, Z, ThetaX, ThetaY, ThetaZ; };
struct CartesianPosition { struct CartesianInfo Coordinates; struct FingersPosition Fingers; };
struct Limitation { float speedParameter1, speedParameter2, speedParameter3, forceParameter1, forceParameter2,
                    forceParameter3, accelerationParameter1, accelerationParameter2, accelerationParameter3; };
struct UserPosition { enum POSITION_TYPE Type; float Delay; struct CartesianInfo CartesianPosition;
                      struct AngularInfo Actuators; enum HAND_MODE HandMode; struct FingersPosition Fingers; };
struct TrajectoryPoint { struct UserPosition Position; int LimitationsActive; int SynchroType; struct Limitation Limitations; };
struct KinovaDevice { char SerialNumber[20]; char Model[20]; int VersionMajor, VersionMinor, VersionRelease, DeviceType, DeviceID; };

static int calls[16];
static int n_devices = 1;
static float force_z = 2.0f;
static struct TrajectoryPoint last_point;
static struct KinovaDevice active;
enum { C_INIT, C_CLOSE, C_DEVICES, C_ACTIVE, C_HOME, C_POS, C_VEL, C_TORQUE, C_FORCE, C_SEND, C_ERASE, C_START, C_STOP };

int InitAPI(void) { calls[C_INIT]++; return 1; }
int CloseAPI(void) { calls[C_CLOSE]++; return 1; }
int GetDevices(struct KinovaDevice devices[20], int *result) {
    calls[C_DEVICES]++;
    for (int i = 0; i < n_devices; i++) {
        memset(&devices[i], 0, sizeof devices[i]);
        strcpy(devices[i].SerialNumber, i == 0 ? "PJ00000001" : "PJ00000002");
        strcpy(devices[i].Model, "JACO2");
        devices[i].VersionMajor = 6; devices[i].DeviceType = 3; devices[i].DeviceID = 40 + i;
    }
    *result = 1;
    return n_devices;
}
int SetActiveDevice(struct KinovaDevice device) { calls[C_ACTIVE]++; active = device; return 1; }
int MoveHome(void) { calls[C_HOME]++; return 1; }
static void fill(struct AngularPosition *r, float a, float step) {
    float *v = &r->Actuators.Actuator1;
    for (int i = 0; i < 7; i++) v[i] = a + step * i;
    r->Fingers.Finger1 = -1; r->Fingers.Finger2 = -2; r->Fingers.Finger3 = -3;
}
int GetAngularPosition(struct AngularPosition *r) { calls[C_POS]++; fill(r, 10.0f, 45.0f); return 1; }
int GetAngularVelocity(struct AngularPosition *r) { calls[C_VEL]++; fill(r, 1.0f, 1.0f); return 1; }
int GetAngularForce(struct AngularPosition *r) { calls[C_TORQUE]++; fill(r, 0.5f, 0.5f); return 1; }
int GetCartesianForce(struct CartesianPosition *r) {
    calls[C_FORCE]++;
    r->Coordinates.X = 0.5f; r->Coordinates.Y = -1.0f; r->Coordinates.Z = force_z;
    r->Coordinates.ThetaX = 0.1f; r->Coordinates.ThetaY = 0.2f; r->Coordinates.ThetaZ = 0.3f;
    return 1;
}
int SendBasicTrajectory(struct TrajectoryPoint point) { calls[C_SEND]++; last_point = point; return 1; }
int EraseAllTrajectories(void) { calls[C_ERASE]++; return 1; }
int StartControlAPI(void) { calls[C_START]++; return 1; }
int StopControlAPI(void) { calls[C_STOP]++; return calls[C_STOP] > 1 ? 1033 : 1; }

int stub_calls(int which) { return calls[which]; }
void stub_last_point(struct TrajectoryPoint *out) { *out = last_point; }
void stub_active(struct KinovaDevice *out) { *out = active; }
void stub_set_devices(int n) { n_devices = n; }
void stub_set_force_z(float z) { force_z = z; }
int stub_sizeof(int which) {
    switch (which) {
        case 0: return sizeof(struct AngularInfo); case 1: return sizeof(struct AngularPosition);
        case 2: return sizeof(struct CartesianPosition); case 3: return sizeof(struct Limitation);
        case 4: return sizeof(struct UserPosition); case 5: return sizeof(struct TrajectoryPoint);
        default: return sizeof(struct KinovaDevice);
    }
}
