"""ROS 2 message definitions (Humble) for writing MCAP bags with ``mcap-ros2-support``.

Each entry is the full ``ros2msg`` text with its dependencies, as ``ros2 bag record`` stores it.
"""

SEP = "\n" + "=" * 80 + "\n"

_TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"
_DURATION = "MSG: builtin_interfaces/Duration\nint32 sec\nuint32 nanosec"
_HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id"
_VECTOR3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z"
_POINT = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z"
_QUAT = "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1"
_POSE = "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation"
_TWIST = "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular"
_COLOR = "MSG: std_msgs/ColorRGBA\nfloat32 r\nfloat32 g\nfloat32 b\nfloat32 a"
_MARKER = """MSG: visualization_msgs/Marker
int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3
std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates
string text
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials"""
_COMPRESSED = "MSG: sensor_msgs/CompressedImage\nstd_msgs/Header header\nstring format\nuint8[] data"
_UV = "MSG: visualization_msgs/UVCoordinate\nfloat32 u\nfloat32 v"
_MESH = "MSG: visualization_msgs/MeshFile\nstring filename\nuint8[] data"


def _join(main: str, *deps: str) -> str:
    return main + "".join(SEP + d for d in deps)


MSGDEFS = {
    "sensor_msgs/msg/LaserScan": _join(
        "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
        "float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\n"
        "float32[] intensities", _HEADER, _TIME),
    "geometry_msgs/msg/Twist": _join("Vector3  linear\nVector3  angular", _VECTOR3),
    "nav_msgs/msg/Odometry": _join(
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist", _HEADER, _TIME,
        "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance", _POSE, _POINT, _QUAT,
        "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance", _TWIST, _VECTOR3),
    "visualization_msgs/msg/MarkerArray": _join("Marker[] markers", _MARKER, _HEADER, _TIME, _POSE, _POINT, _QUAT,
                                                _VECTOR3, _COLOR, _DURATION, _COMPRESSED, _UV, _MESH),
    "tf2_msgs/msg/TFMessage": _join(
        "geometry_msgs/TransformStamped[] transforms",
        "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform",
        _HEADER, _TIME, "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation", _VECTOR3, _QUAT),
    "std_msgs/msg/String": "string data",
}
