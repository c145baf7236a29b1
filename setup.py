"""iiwa_rl: one ament_python distribution installing iiwa_rl_sim, iiwa_rl_policy and
iiwa_rl_curriculum, their ``ros2 run`` executables and the ``iiwa-rl`` CLI."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "iiwa_rl"
ROS_PACKAGES = ("iiwa_rl_sim", "iiwa_rl_policy", "iiwa_rl_curriculum")

data_files = [
    ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
    (f"share/{PACKAGE}", ["package.xml"]),
    (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml") + glob("config/*.xml") + glob("config/*.rviz")
                                       + glob("config/*.json"))),
    (f"share/{PACKAGE}/config/train", sorted(glob("config/train/*.yaml"))),
    (f"share/{PACKAGE}/config/studies", sorted(glob("config/studies/*.yaml"))),
    (f"share/{PACKAGE}/launch", sorted(glob("launch/*.py"))),
    # the bundled model (iiwa_rl_sim.paths.BUNDLED_MODEL), so an installed `iiwa-rl up` runs it from anywhere
    (f"share/{PACKAGE}/models/curriculum_sac_her_deploy", sorted(glob("models/curriculum_sac_her_deploy/*"))),
]
for pkg in ROS_PACKAGES:
    # `ros2 run PKG EXE` looks for the marker of PKG and then <prefix>/lib/PKG/EXE.
    data_files += [
        ("share/ament_index/resource_index/packages", [f"resource/{pkg}"]),
        (f"share/{pkg}", ["package.xml"]),
        (f"lib/{pkg}", sorted(glob(f"scripts/ros2/{pkg}/*"))),
    ]

setup(
    name=PACKAGE,
    version="0.1.0",
    description="ROS 2 control and training stack for a simulated KUKA iiwa (Curriculum-SAC-HER)",
    license="Apache-2.0",
    python_requires=">=3.10",
    packages=find_packages(include=["iiwa_rl_sim*", "iiwa_rl_policy*", "iiwa_rl_curriculum*"]),
    data_files=data_files,
    install_requires=[
        "torch>=2.13.0,<3",
        "ros-jazzy-rclpy[fastrtps]>=7.1.6,<8",
        "ros-jazzy-common-interfaces>=5.3.6,<6",
        "ros-jazzy-std-srvs>=5.3.6,<6",
        "pybullet>=3.2.7,<4",
        "stable-baselines3>=2.9.2,<3",
        "gymnasium>=1.4.0,<2",
        "numpy>=2.4.6,<3",
        "mcap>=1.6.0,<2",
        "PyYAML>=6.0.4,<7",
        "tqdm>=4.70.1,<5",
        "rich>=15.0.0,<16",
        "tensorboard>=2.21.0,<3",
        "matplotlib>=3.11.2,<4",
        "scipy>=1.17.1,<2",
    ],
    extras_require={
        "test": ["pytest>=9.2.0,<10", "rosbags>=0.11.9,<0.12", "import-linter>=2.17,<3", "psutil>=7.2.2,<8",
                 "pytest-xdist>=3.8.0,<4"],  # import-linter: test_architecture; psutil: the Ray sockets test
        "ray": ["ray>=2.61.0,<3"],  # iiwa-rl study run --backend ray
        "render": ["imageio>=2.38.1,<3", "imageio-ffmpeg>=0.8.1,<0.9"],  # iiwa-rl render --out clip.mp4 (a GIF needs only Pillow)
        # iiwa-rl train --backend sbx (SBX's JAX SAC, iiwa_rl_policy/training/sbx_backend.py)
        "sbx": ["sbx-rl>=0.28.0,<0.29", "jax>=0.10.2,<0.11", "jaxlib>=0.10.2,<0.11", "flax>=0.12.8,<0.13", "optax>=0.2.9,<0.3",
                "tfp-nightly>=0.26.0.dev0"],
        "colcon": [
            "colcon-core>=0.21.3,<0.22",
            "colcon-ros>=0.5.0,<0.6",
            "colcon-python-setup-py>=0.2.9,<0.3",
            "colcon-cmake>=0.2.30,<0.3",
            "colcon-package-selection>=0.2.10,<0.3",
            "colcon-output>=0.2.15,<0.3",
        ],
    },
    zip_safe=True,
    entry_points={
        "console_scripts": [
            "iiwa-rl = iiwa_rl_policy.cli.main:main",
            "sim_node = iiwa_rl_sim.sim_node:main",
            "policy_node = iiwa_rl_policy.policy_node:main",
            "curriculum_node = iiwa_rl_curriculum.curriculum_node:main",
        ],
    },
)
