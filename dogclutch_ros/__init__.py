"""Dog clutch engagement simulator (Aljawabrah & Lovas 2023) for ROS 2."""
