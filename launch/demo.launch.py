"""Launch the simulated arm, the posture controller, the simulated person and the recorder.

    ros2 launch lwa4_posture_control demo.launch.py [mode:=realtime|lockstep]
        [objective:=minimize_force|maximize_force|minimize_effective_mass|none]
        [duration:=0.0] [record:=true] [bag:=lwa4_demo_bag] [live:=none|bridge|server]
        [robot:=lwa4d|panda|ur5|/path/to/robot.yaml]

live:=bridge adds robot_state_publisher (/tf from /joint_states) and foxglove_bridge on
127.0.0.1:8765; live:=server adds this package's foxglove_server instead (the PyPI path's
viewer). Either way open ws://127.0.0.1:8765 in Foxglove with config/foxglove_layout.json.

Parameters come from the package's config/*.yaml, then the robot's (robot:=NAME|FILE, default
lwa4d: config/robots/<name>.yaml's joints, rest posture, frames, scene and gains,
``RobotDescription.node_parameters``; docs/robots.md); the launch arguments override them. The
loops run at SCHED_FIFO 50 and the recorder at 20 (their realtime_priority defaults, as with
`ros2 run`); mode:=lockstep gives the controller and the recorder realtime_priority 0 (sim_arm
asks for nothing in lockstep), as `lwa4 demo --mode lockstep` does.
(`lwa4 demo` starts the same executables as processes where `ros2 launch` is unavailable.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.conditions import IfCondition, LaunchConfigurationEquals
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from lwa4_posture_control.nodes.scheduling import LOCKSTEP_PARAMETERS

PACKAGE = 'lwa4_posture_control'


def _config(name):
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def _robot_nodes(context):
    """The nodes whose model and parameters follow robot:= (resolved at launch time);
    lockstep: the controller and the recorder at normal scheduling (LOCKSTEP_PARAMETERS)."""
    from lwa4_posture_control.core.robot.description import load_robot
    robot = load_robot(LaunchConfiguration('robot').perform(context))
    lockstep = LaunchConfiguration('mode').perform(context) == 'lockstep'
    scheduling = [LOCKSTEP_PARAMETERS] if lockstep else []

    def node(executable, *extra, condition=None):
        return Node(package=PACKAGE, executable=executable, name=executable, output='screen',
                    parameters=[_config(f'{executable}.yaml'), robot.node_parameters(executable),
                                *extra], condition=condition)

    controller = node('posture_controller', {'objective': LaunchConfiguration('objective')},
                      *scheduling)
    recorder = Node(
        package=PACKAGE, executable='recorder', name='recorder', output='screen',
        parameters=[_config('recorder.yaml'), {'output': LaunchConfiguration('bag')}] + scheduling,
        condition=IfCondition(LaunchConfiguration('record')))
    # a double (the schema's type) also for duration:=10 on the command line
    sim_arm = node('sim_arm', {'mode': LaunchConfiguration('mode'),
                               'duration': ParameterValue(LaunchConfiguration('duration'),
                                                          value_type=float)})
    # the live view, ROS install: the standard nodes; PyPI-style: our foxglove_server
    state_publisher = Node(
        package='robot_state_publisher', executable='robot_state_publisher',
        name='robot_state_publisher', output='screen',
        parameters=[{'robot_description': robot.annotated_urdf()}],
        condition=LaunchConfigurationEquals('live', 'bridge'))
    live_server = node('foxglove_server', condition=LaunchConfigurationEquals('live', 'server'))
    return [state_publisher, live_server, recorder, controller, node('human_publisher'), sim_arm,
            # The run ends when the simulation does (duration > 0): stop everything else.
            RegisterEventHandler(OnProcessExit(
                target_action=sim_arm,
                on_exit=[EmitEvent(event=Shutdown(reason='sim_arm exited'))]))]


def generate_launch_description():
    bridge = Node(
        package='foxglove_bridge', executable='foxglove_bridge', name='foxglove_bridge',
        output='screen', parameters=[{'address': '127.0.0.1', 'port': 8765}],
        condition=LaunchConfigurationEquals('live', 'bridge'))

    return LaunchDescription([
        DeclareLaunchArgument('mode', default_value='realtime',
                              description='sim_arm mode: realtime | lockstep'),
        DeclareLaunchArgument('objective', default_value='minimize_force',
                              description='minimize_force | maximize_force | '
                                          'minimize_effective_mass | none'),
        DeclareLaunchArgument('duration', default_value='0.0',
                              description='simulated seconds before sim_arm exits (0 = forever)'),
        DeclareLaunchArgument('record', default_value='true',
                              description='start the recorder (rosbag2 MCAP)'),
        DeclareLaunchArgument('bag', default_value='lwa4_demo_bag',
                              description='bag directory the recorder writes'),
        DeclareLaunchArgument('live', default_value='none',
                              description='live view: none | bridge (robot_state_publisher + '
                                          'foxglove_bridge) | server (foxglove_server)'),
        DeclareLaunchArgument('robot', default_value='lwa4d',
                              description='the arm: lwa4d | panda | ur5 (config/robots/) or a '
                                          'robot description file'),
        bridge,
        OpaqueFunction(function=_robot_nodes),
    ])
