from sb3_stabq.aql.aql import AQL, AQLThesis
from sb3_stabq.td2gn.policies import MlpPolicy, MultiInputPolicy

__all__ = ["AQL", "AQLThesis", "MlpPolicy", "MultiInputPolicy"]
