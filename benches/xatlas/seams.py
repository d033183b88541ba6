# seam length, chart count of an unwrapped OBJ (v/vt faces), welded by exact position
import sys, numpy as np, collections, math, json
def load(p):
    V=[];T=[];F=[]
    for l in open(p):
        t=l.split()
        if not t: continue
        if t[0]=='v': V.append(list(map(float,t[1:4])))
        elif t[0]=='vt': T.append(list(map(float,t[1:3])))
        elif t[0]=='f':
            c=[x.split('/') for x in t[1:]]
            F.append([(int(a[0])-1, int(a[1])-1 if len(a)>1 and a[1] else -1) for a in c])
    return np.array(V),np.array(T),F
V,T,F=load(sys.argv[1])
key={}
wid=[key.setdefault(tuple(p),len(key)) for p in V]
edges=collections.defaultdict(list)
for fi,f in enumerate(F):
    for i in range(3):
        (a,ta),(b,tb)=f[i],f[(i+1)%3]
        wa,wb=wid[a],wid[b]
        if wa==wb: continue
        k=(min(wa,wb),max(wa,wb))
        uva=tuple(T[ta]); uvb=tuple(T[tb])
        if wa>wb: uva,uvb=uvb,uva
        edges[k].append((uva,uvb))
P={w:V[i] for i,w in enumerate(wid)}
seam=0.0; n=0
for k,lst in edges.items():
    if len(lst)>=2 and len(set(lst))>1:
        seam+=np.linalg.norm(P[k[0]]-P[k[1]]); n+=1
area=0.0
for f in F:
    a,b,c=[V[x[0]] for x in f]
    area+=np.linalg.norm(np.cross(b-a,c-a))/2
print(json.dumps({"seam_edges":n,"seam_length":seam,"seam_rel":seam/math.sqrt(area)}))
