from sb3_stabq.td2gn.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, TD2GNPolicy
from sb3_stabq.td2gn.td2gn import TD2GN, TD2GNThesis

__all__ = ["TD2GN", "CnnPolicy", "MlpPolicy", "MultiInputPolicy", "TD2GNPolicy", "TD2GNThesis"]
